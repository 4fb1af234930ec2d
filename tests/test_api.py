"""The public API: every name in ``sec_format.__all__`` resolves, and no submodule shadows a function."""

from __future__ import annotations

import importlib
import pkgutil
import types
from pathlib import Path

import sec_format


def test_every_export_resolves_and_is_not_a_module() -> None:
    # import every submodule first: a submodule named like a function would replace it on the package
    for info in pkgutil.walk_packages(sec_format.__path__, "sec_format."):
        importlib.import_module(info.name)
    for name in sec_format.__all__:
        value = getattr(sec_format, name)
        assert not isinstance(value, types.ModuleType), f"sec_format.{name} is a module, not the API object"


def test_converters_and_data_packages_import_as_installed() -> None:
    from importlib import resources

    import sec_format.converters.registry  # noqa: F401

    assert resources.files("sec_format.schema_files").joinpath("sec.schema.json").is_file()
    assert resources.files("sec_format.ontology_files").joinpath("sec.ttl").is_file()


def test_every_shipped_ontology_file_is_package_data() -> None:
    """Each file access.FILES names (the prototype module of 1.4.0 too) matches pyproject's package-data, so the
    wheel holds it, and importlib.resources finds it."""
    import fnmatch
    import tomllib
    from importlib import resources

    from sec_format.ontology import access as O

    config = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text(encoding="utf-8"))
    globs = config["tool"]["setuptools"]["package-data"]["sec_format.ontology_files"]
    for name in O.FILES.values():
        assert any(fnmatch.fnmatch(name, g) for g in globs), name
        assert resources.files("sec_format.ontology_files").joinpath(name).is_file(), name
