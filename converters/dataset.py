"""Labelled data sets for ``sec evaluate``: a folder of class folders (the MANIAC layout) or a CSV of ``path,label``.

* A folder whose sub-folders are classes: every entry of a class folder (a
  file, or a recording folder such as MANIAC's ``Chopping_01/``) is one SEC of
  that class. MANIAC's ``CHOPPING_SECs`` is the class ``chopping``; other folder
  names are the class as they are.
* A ``.csv`` file with the columns ``path,label`` (a header line is optional);
  relative paths are relative to the CSV file.

Every problem is reported with the file (and CSV line), all of them at once.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Any

from ..core.errors import Diagnostic, Location, ReadError, SecError, Severity
from ..core.model import SEC

__all__ = ["read_dataset", "dataset_entries"]

_SKIP = {".git", "__pycache__", ".DS_Store"}


def _class_name(folder: Path) -> str:
    from .maniac import class_label

    return class_label(folder) or folder.name


def dataset_entries(path: str | os.PathLike[str]) -> list[tuple[str, str]]:
    """``(file, label)`` of every item of a data set, sorted by label then file; refuses what cannot be one."""
    base = Path(path)
    where = Location(file=str(base))
    if base.is_file() and base.suffix.lower() == ".csv":
        return _csv_entries(base)
    if not base.is_dir():
        raise ReadError("not a folder of class folders nor a .csv of path,label", where, "dataset")
    out: list[tuple[str, str]] = []
    for cls in sorted(c for c in base.iterdir() if c.is_dir() and c.name not in _SKIP and not c.name.startswith(".")):
        label = _class_name(cls)
        for item in sorted(cls.iterdir(), key=lambda p: p.name):
            if item.name in _SKIP or item.name.startswith(".") or item.name.lower() in ("readme", "readme.md"):
                continue
            out.append((str(item), label))
    if not out:
        raise ReadError("the folder holds no class folders with items (expected DATA/CLASS/item)", where, "dataset-empty")
    return out


def _csv_entries(file: Path) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    problems: list[Diagnostic] = []
    try:
        text = file.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ReadError(f"cannot read: {exc}", Location(file=str(file)), "io") from None
    for n, row in enumerate(csv.reader(text.splitlines()), 1):
        if not row or all(not c.strip() for c in row):
            continue
        if n == 1 and [c.strip().lower() for c in row[:2]] == ["path", "label"]:
            continue
        if len(row) < 2 or not row[0].strip() or not row[1].strip():
            problems.append(Diagnostic("dataset", "expected 'path,label'", Severity.ERROR, Location(file=str(file), line=n)))
            continue
        p = Path(row[0].strip())
        p = p if p.is_absolute() else file.parent / p
        if not p.exists():
            problems.append(Diagnostic("dataset-missing", f"no such file or folder: {row[0].strip()}", Severity.ERROR,
                                       Location(file=str(file), line=n)))
            continue
        out.append((str(p), row[1].strip()))
    if problems:
        raise ReadError(problems)
    if not out:
        raise ReadError("the CSV names no items", Location(file=str(file)), "dataset-empty")
    return sorted(out, key=lambda t: (t[1], t[0]))


def read_dataset(path: str | os.PathLike[str], format: str | None = None, **options: Any) -> list[tuple[str, str, SEC]]:
    """``(file, label, SEC)`` of every item of a data set; every unreadable item is reported together."""
    from .registry import read

    items: list[tuple[str, str, SEC]] = []
    problems: list[Diagnostic] = []
    for file, label in dataset_entries(path):
        try:
            items.append((file, label, read(file, format, **options)))
        except SecError as exc:
            problems.extend(exc.with_file(file).diagnostics)
        except (OSError, ValueError) as exc:
            problems.append(Diagnostic("unreadable", str(exc), Severity.ERROR, Location(file=file)))
    if problems:
        raise ReadError(problems)
    return items
