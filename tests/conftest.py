"""Shared fixtures: paths to the test data and to ../shared (skipped cleanly when absent)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

HERE = Path(__file__).parent
DATA = HERE / "data"
#: ../shared beside the repository (the MANIAC recordings, the GraphML XSD); absent on a user's clone
SHARED = Path(os.environ.get("SEC_SHARED", HERE.parent.parent / "shared"))


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", default=False, help="also run slow soak/fuzz tests")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return DATA


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    if not SHARED.is_dir():
        pytest.skip("../shared is not beside the repository")
    return SHARED


@pytest.fixture(scope="session")
def maniac_dir(shared_dir: Path) -> Path:
    path = shared_dir / "data" / "maniac" / "training"
    if not path.is_dir():
        pytest.skip("MANIAC training data not in ../shared")
    return path


@pytest.fixture(scope="session")
def graphml_xsd(shared_dir: Path) -> Path:
    path = shared_dir / "xsd" / "graphml-1.0" / "graphml.xsd"
    if not path.is_file():
        pytest.skip("GraphML XSD not in ../shared")
    return path
