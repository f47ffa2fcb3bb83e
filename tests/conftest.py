"""Shared test setup: the examples, the `--update-goldens` option (golden files under tests/golden/), the
dependency versions in the test run's header, and the Hypothesis profiles.

Hypothesis runs derandomized by default (profile `derandomized`: the same examples on every run, so the suite
passes or fails by the code, not by luck). The tests marked `slow` are left out of the default run
(pyproject.toml: `-m "not slow"`); `-m slow` runs them alone, under the `thorough` profile (still
derandomized, ten times as many examples: see `examples`) unless a profile is named. The `random` profile
draws fresh random examples, as many as `thorough`, for exploration: `LMOBJ_HYPOTHESIS=random python -m
pytest -m slow` (or `--hypothesis-profile=random`); a case it finds becomes a named regression test.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings
from hypothesis_profiles import THOROUGH

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def pytest_report_header(config):
    """The versions of lmobj's dependencies this run tests (pyproject.toml bounds them)."""
    import re
    import tomllib
    from importlib.metadata import PackageNotFoundError, version

    names = [re.match(r"[A-Za-z0-9_.-]+", r).group(0) for r in
             tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["dependencies"]]
    found = []
    for name in names:
        try:
            found.append(f"{name} {version(name)}")
        except PackageNotFoundError:
            found.append(f"{name} (not installed)")
    return "dependencies tested: " + ", ".join(found)


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite golden files under tests/golden/ instead of comparing (review the diff!)")


def _asks_for_slow(config) -> bool:
    expr = config.getoption("markexpr") or ""
    return "slow" in expr and "not slow" not in expr


@pytest.hookimpl(trylast=True)
def pytest_configure(config):
    # after Hypothesis's own plugin has loaded a profile named by --hypothesis-profile
    if _asks_for_slow(config) and not config.getoption("hypothesis_profile", None) \
            and "LMOBJ_HYPOTHESIS" not in os.environ:
        settings.load_profile(THOROUGH)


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


def sampled(values, keep) -> list:
    """A parametrized test's values: those ``keep(value)`` accepts run in the default suite, a representative
    sample; the others are marked ``slow`` and run in CI's second step (``-m slow``) with the long trials.
    A tuple value is the arguments of several parameters."""
    out = []
    for v in values:
        args = v if isinstance(v, tuple) else (v,)
        out.append(v if keep(v) else pytest.param(*args, marks=pytest.mark.slow))
    return out
