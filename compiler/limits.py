"""The limits on what enters the compiler, each with its unit; docs/design.md ("Limits") gives the reasons.

Numbers: every number a program or a world writes or computes from constants is finite and at most
:data:`MAX_MAGNITUDE` in magnitude; a direction (a vector that only says which way) is longer than
:data:`MIN_DIRECTION`; a length that sizes a solid is at least :data:`MIN_LENGTH`. The geometry and
the solver may assume so.

Files: a file a program or a world names is read only when it is a regular file of at most
:data:`MAX_INPUT_BYTES`.

Diagnostics: a rendered diagnostic shows at most :data:`LINE_WINDOW` characters of its source line
around the span, and at most :data:`MAX_ERRORS` errors are rendered (then "N more errors").
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

#: mm, degrees, newtons, …: a million kilometres in mm — far beyond any cell, far below float overflow
#: (a product of two such numbers, a norm of a vector of them, stay finite)
MAX_MAGNITUDE = 1e9

#: below this length a vector is the zero vector and gives no direction
MIN_DIRECTION = 1e-12

#: mm: the smallest dimension of a box, radius or height of a cylinder (a micrometre's thousandth)
MIN_LENGTH = 1e-6

#: the slowest speed a motion takes, as a fraction of the fastest (VITESSE 0.001)
MIN_SPEED = 0.001

#: bytes: the largest program, world, URDF or model file read (16 MiB)
MAX_INPUT_BYTES = 16 * 1024 * 1024

#: characters of a source line shown under a diagnostic
LINE_WINDOW = 160

#: errors rendered before "N more errors" (warnings count too once this many are shown)
MAX_ERRORS = 100


def in_range(value: ArrayLike) -> bool:
    """Whether a number, or every component of a vector, is finite and at most MAX_MAGNITUDE."""
    a = np.asarray(value, float)
    return bool(np.all(np.isfinite(a)) and (a.size == 0 or float(np.max(np.abs(a))) <= MAX_MAGNITUDE))


def range_message(value: ArrayLike) -> str:
    """Why ``value`` is out of range, for a diagnostic."""
    a = np.asarray(value, float)
    if not np.all(np.isfinite(a)):
        bad = next(float(x) for x in a.ravel() if not math.isfinite(float(x)))
        return f"the value is not a finite number ({bad})"
    return f"the value is too large (more than {MAX_MAGNITUDE:g} in magnitude)"
