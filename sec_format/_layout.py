"""Make a source checkout import like the installed wheel.

Installed, ``converters/``, ``ontology/`` and ``schemas/`` live inside the
package as ``sec_format.converters``, ``sec_format.ontology_files`` and
``sec_format.schema_files`` (see ``[tool.setuptools.package-dir]``). When
Python imports ``sec_format`` straight from the repository (``python -m pytest``
puts the working directory first on ``sys.path``), this finder maps the same
names onto the top-level folders, so both layouts behave alike.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Sequence

_SUBPACKAGES = {"converters": "converters", "ontology_files": "ontology", "schema_files": "schemas"}


class _SourceTreeFinder:
    def __init__(self, root: Path) -> None:
        self.root = root

    def find_spec(self, fullname: str, path: Sequence[str] | None = None, target: ModuleType | None = None
                  ) -> importlib.machinery.ModuleSpec | None:
        prefix, _, name = fullname.partition(".")
        if prefix != "sec_format" or name not in _SUBPACKAGES:
            return None
        folder = self.root / _SUBPACKAGES[name]
        return importlib.util.spec_from_file_location(fullname, folder / "__init__.py",
                                                      submodule_search_locations=[str(folder)])


def install(package_dir: Path) -> None:
    """Register the finder when ``sec_format`` is imported from a source checkout."""
    root = package_dir.parent
    if (package_dir / "converters").exists() or not (root / "converters" / "registry.py").is_file():
        return  # installed wheel: the subpackages are real folders
    if not any(isinstance(f, _SourceTreeFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, _SourceTreeFinder(root))
