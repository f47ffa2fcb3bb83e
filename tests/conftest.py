"""Shared test setup: the examples and the `--update-goldens` option (golden files under tests/golden/)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite golden files under tests/golden/ instead of comparing (review the diff!)")


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory):
    """Robot descriptions are cached on disk; tests use a cache of their own."""
    old = os.environ.get("LMOBJ_CACHE_DIR")
    os.environ["LMOBJ_CACHE_DIR"] = str(tmp_path_factory.mktemp("lmobj-cache"))
    yield
    if old is None:
        os.environ.pop("LMOBJ_CACHE_DIR", None)
    else:
        os.environ["LMOBJ_CACHE_DIR"] = old


@pytest.fixture
def update_goldens(request) -> bool:
    return request.config.getoption("--update-goldens")


def example_programs() -> list[Path]:
    return sorted(EXAMPLES.glob("*/*.lmo"))


def example_worlds() -> list[Path]:
    return sorted(EXAMPLES.glob("*/*.lmw"))
