"""The public API: every name in ``sec_format.__all__`` resolves, and no submodule shadows a function."""

from __future__ import annotations

import importlib
import pkgutil
import types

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
