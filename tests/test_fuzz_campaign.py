"""The fuzz campaign of tests/fuzzing.py: generated and mutated programs and worlds through the whole
compiler, each under a time limit — no internal error, no diagnostic without a span, no input over 5 s.
A small sample runs in the default suite; ``-m slow`` runs the long campaign (``LMOBJ_FUZZ_COUNT``
inputs, default 1,000 — about 8 minutes of one core, what CI's slow step can afford; 100,000 take
about 14 hours; ``LMOBJ_FUZZ_SEED``) and prints its count and classes."""

from __future__ import annotations

import os

import pytest

import fuzzing


def _report(found: fuzzing.Findings) -> str:
    return "\n".join(f"{n} × {cls}\n    {found.examples[cls][:400]!r}" for cls, n in found.classes.most_common())


def test_the_fuzzer_finds_what_it_looks_for(monkeypatch):
    """A fault injected in the checker is found and classified (the harness is not blind)."""
    from lmobj.compiler import pipeline

    def broken(program, world, diags):
        return 1 / 0
    monkeypatch.setattr(pipeline, "check", broken)
    found = fuzzing.campaign(8, seed=3)
    assert any(cls.startswith("E999 ZeroDivisionError") for cls in found.classes), found.classes


def test_a_sample_of_the_campaign():
    found = fuzzing.campaign(12, seed=0)
    assert found.count == 12
    assert not found.classes, _report(found)


@pytest.mark.slow
def test_the_long_campaign():
    count = int(os.environ.get("LMOBJ_FUZZ_COUNT", "1000"))
    found = fuzzing.campaign(count, seed=int(os.environ.get("LMOBJ_FUZZ_SEED", "1")))
    print(f"\n{found.count} inputs, slowest {found.slowest:.2f} s\n" + _report(found))
    assert not found.classes, _report(found)
