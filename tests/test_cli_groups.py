"""A group called without a subcommand prints its help (exit 0); a mistyped command gets a hint."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest


def run(*args: str) -> "subprocess.CompletedProcess[str]":
    return subprocess.run([sys.executable, "-m", "sec_format.cli", *args], capture_output=True, text=True,
                          timeout=120, cwd=Path(__file__).parent)


@pytest.mark.parametrize("group, commands", [((), ("validate", "classify", "store")), (("ontology",), ("info", "check")),
                                            (("store",), ("add", "info"))])
def test_a_bare_group_prints_its_readable_help(group: tuple[str, ...], commands: tuple[str, ...]) -> None:
    out = run(*group)
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""
    assert out.stdout.startswith("Usage: sec") and "\\x0a" not in out.stdout and "\nCommands:\n" in out.stdout
    for name in commands:
        assert f"\n  {name} " in out.stdout
    assert out.stdout == run(*group, "--help").stdout


@pytest.mark.parametrize("args, hint", [(("classfy", "x.json"), "'classify'"), (("store", "ad"), "'add'"),
                                       (("ontology", "chek"), "'check'"), (("valdate",), "'validate' or 'evaluate'")])
def test_a_mistyped_command_names_the_closest_ones(args: tuple[str, ...], hint: str) -> None:
    out = run(*args)
    assert out.returncode == 64
    last = out.stderr.strip().splitlines()[-1]
    assert f"No such command '{args[0] if args[0] not in ('store', 'ontology') else args[1]}'" in last
    assert f"(Did you mean {hint}?)" in last and last.endswith("[usage]") and ": error: " in last


def test_an_unknown_command_with_no_close_name_has_no_hint() -> None:
    out = run("zzzz")
    assert out.returncode == 64 and "No such command 'zzzz'. [usage]" in out.stderr and "Did you mean" not in out.stderr
