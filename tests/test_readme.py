"""README keeps exactly two fresh-machine commands near the top, and CI runs the test one verbatim."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parent.parent


def quick_start_commands() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [block.strip() for block in re.findall(r"```sh\n(.*?)```", section, re.S)]


def test_exactly_two_commands_main_job_then_tests() -> None:
    commands = quick_start_commands()
    assert len(commands) == 2 and all("\n" not in c for c in commands)
    install, tests = commands
    assert "python3 -m venv" in install and install.endswith("sec demo")
    assert "python3 -m venv" in tests and "pytest" in tests and "[test]" in tests


def test_ci_runs_the_readme_test_command() -> None:
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert quick_start_commands()[1] in ci.splitlines()


#: ``pip install sec``, ``pip install 'sec[sim]'``, ``"sec[dask]"``: the name ``sec`` on the package index is another
#: project's, so no doc, message or script may send a user there.
_OLD_NAME = re.compile(r"""pip\s+install\s+(?:-\S+\s+)*['"]?sec(?:\[|['"]?(?:\s|$))|['"`]sec\[(?:sim|dask|parquet|ros2|protobuf|test)\]""")


def test_no_install_line_names_the_taken_distribution() -> None:
    import tomllib

    assert tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["name"] == "sec-format"
    hits = []
    for path in sorted(ROOT.rglob("*")):
        rel = path.relative_to(ROOT)
        if not path.is_file() or rel.parts[0].startswith(".venv") or rel.parts[0] in {".git", "build"} \
                or path.suffix not in {".py", ".md", ".toml", ".txt", ".cfg", ""} or path == Path(__file__):
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if _OLD_NAME.search(line):
                hits.append(f"{rel}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_old_name_pattern_catches_the_old_forms() -> None:
    for line in ["pip install 'sec[sim]'", 'pip install "sec[dask]"', "pip install sec", "pip install -U sec",
                 "use `sec[parquet]`"]:
        assert _OLD_NAME.search(line), line
    for line in ["pip install 'sec-format[sim]'", "pip install -e '.[test]'", "pip install sec-format",
                 "pip install mcap-ros2-support", "sec[k] is column k"]:
        assert not _OLD_NAME.search(line), line
