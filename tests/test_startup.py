"""Imports on demand (issue 24, item 2): what ``sec --help``, ``sec classify --help``, ``sec validate`` and
``import sec_format.recognition`` import, and that ``sec --help`` lists the commands as their own help says.

Each check runs in a fresh interpreter and reads ``sys.modules`` there: a module set, never a time.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import click
import pytest

from sec_format.cli import COMMANDS, SUMMARIES, LazyGroup, cli

DATA = Path(__file__).parent / "data"

#: heavy on import (hundreds of ms together), needed only by the paths that compute with them
HEAVY = ("scipy", "matplotlib", "pyoxigraph", "numpy", "networkx", "rdflib", "owlready2", "lxml", "mcap", "dask")

_PROBE = """
import json, sys
{setup}
print(json.dumps(sorted({{m.split(".")[0] for m in sys.modules}} | {{m for m in sys.modules if m.startswith("sec_format")}})))
"""

_RUN_CLI = """
from sec_format.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
"""


def _modules(setup: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", _PROBE.format(setup=setup)], capture_output=True, text=True,
                         check=True, cwd=DATA.parent.parent).stdout
    return set(json.loads(out.splitlines()[-1]))


def _cli_modules(*argv: str) -> set[str]:
    return _modules(_RUN_CLI.format(argv=list(argv)))


def test_sec_help_imports_no_command_module_and_nothing_heavy() -> None:
    mods = _cli_modules("--help")
    assert not {m for m in mods if m.startswith("sec_format.commands.") and m not in
                ("sec_format.commands._group", "sec_format.commands._help")}
    assert not set(HEAVY) & mods
    assert "sec_format.scale" not in mods and "jsonschema" not in mods


def test_sec_classify_help_imports_no_numeric_or_ontology_library() -> None:
    mods = _cli_modules("classify", "--help")
    assert not set(HEAVY) & mods, set(HEAVY) & mods
    assert "sec_format.recognition.similarity" not in mods


def test_sec_validate_of_a_document_without_a_claim_imports_no_numeric_or_ontology_library() -> None:
    doc = DATA / "similarity" / "put-on-top.json"
    assert "manipulation" not in json.loads(doc.read_text())  # a claim is checked against the ontology (pyoxigraph)
    mods = _cli_modules("validate", str(doc))
    assert not set(HEAVY) & mods, set(HEAVY) & mods


def test_sec_classify_with_models_imports_no_jsonschema_for_sound_model_files(tmp_path: Path) -> None:
    """The model files' meta passes the compiled schema check (core.schema.surely_valid): jsonschema (0.1-0.2 s
    to import and build) is left for a file that fails it; nor do scipy, matplotlib or dask load."""
    from click.testing import CliRunner

    small = DATA / "maniac" / "small"
    models = tmp_path / "models"
    r = CliRunner().invoke(cli, ["learn", str(small), "-o", str(models), "-q"])
    assert r.exit_code == 0, r.output
    one = sorted((small / "CUTTING_SECs").iterdir())[0]
    mods = _cli_modules("classify", "--models", str(models), str(one), "--no-prototypes")
    assert "sec_format.recognition.models" in mods  # it did classify
    assert not {"jsonschema", "scipy", "matplotlib", "dask", "networkx", "rdflib"} & mods


def test_import_sec_format_recognition_is_light() -> None:
    mods = _modules("import sec_format.recognition")
    assert not set(HEAVY) & mods, set(HEAVY) & mods


@pytest.mark.parametrize("width", [40, 80, 132])
def test_sec_help_lists_each_command_as_its_own_help_says(width: int) -> None:
    """The listing from SUMMARIES is what click printed when it imported every command to list it."""
    ctx = click.Context(cli, info_name="sec", terminal_width=width, max_content_width=width)

    def listing(format_commands: Any) -> str:
        formatter = ctx.make_formatter()
        format_commands(cli, ctx, formatter)
        return formatter.getvalue()

    assert listing(LazyGroup.format_commands) == listing(click.Group.format_commands)  # the reference imports each
    for name in COMMANDS:
        cmd = cli.get_command(ctx, name)
        assert cmd is not None and not cmd.hidden and not cmd.deprecated
        assert SUMMARIES[name] == (cmd.help or "").partition("\n\n")[0], name
