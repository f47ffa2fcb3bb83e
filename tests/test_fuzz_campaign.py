"""The fuzz campaign of tests/fuzzing.py: generated and mutated programs and worlds through the whole
compiler, each under a time limit — no internal error, no diagnostic without a span, no input over 5 s.
A small sample runs in the default suite; ``-m slow`` runs the long campaign (``LMOBJ_FUZZ_COUNT``
inputs, default 100,000, in 20 seeded chunks from ``LMOBJ_FUZZ_SEED``, default 1: about 20 minutes of
one core, 10 on CI's two) and prints each chunk's count and classes."""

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


#: the long campaign: CHUNKS seeded chunks (xdist spreads them over the cores), LMOBJ_FUZZ_COUNT inputs in all
CHUNKS = 20


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_the_long_campaign(chunk):
    count = int(os.environ.get("LMOBJ_FUZZ_COUNT", "100000")) // CHUNKS
    seed = int(os.environ.get("LMOBJ_FUZZ_SEED", "1")) + chunk
    found = fuzzing.campaign(count, seed=seed)
    print(f"\nseed {seed}: {found.count} inputs, slowest {found.slowest:.2f} s\n" + _report(found))
    assert not found.classes, _report(found)
