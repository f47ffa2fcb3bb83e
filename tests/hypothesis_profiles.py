"""Hypothesis profiles (loaded by conftest.py): `derandomized`, the default; `thorough`, derandomized with ten
times as many examples as the tests ask for by `examples(n)`, which `-m slow` selects (conftest.py), so CI's
slow step passes or fails by the code, never by luck; and `random`: fresh random examples, ten times as many
(`LMOBJ_HYPOTHESIS=random` or pytest's `--hypothesis-profile=random`), for exploration by hand.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

DERANDOMIZED, THOROUGH, RANDOM = "derandomized", "thorough", "random"
_COMMON = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile(DERANDOMIZED, derandomize=True, database=None, print_blob=True, **_COMMON)
settings.register_profile(THOROUGH, derandomize=True, database=None, print_blob=True, **_COMMON)
settings.register_profile(RANDOM, derandomize=False, max_examples=1000, print_blob=True, **_COMMON)
PROFILE = os.environ.get("LMOBJ_HYPOTHESIS", DERANDOMIZED)
settings.load_profile(PROFILE)


def current() -> str:
    """The name of the profile in force (the environment's, pytest's --hypothesis-profile, or `thorough`
    under -m slow: conftest.py)."""
    return getattr(settings, "_current_profile", None) or PROFILE


def examples(n: int) -> int:
    """How many examples a test asking for ``n`` runs under the current profile."""
    return n * 10 if current() in (THOROUGH, RANDOM) else n
