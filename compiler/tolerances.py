"""The tolerances of the code's comparisons, in one place, each with its unit.

Three kinds, which should not be mixed:

- **zero tests** guard a division or pick a fallback: below them a quantity has no direction, no axis,
  no area. They never decide a result the user sees;
- **equality** of computed values: two points, poses, directions or joint values this close are one
  (the rounding of a value computed at a bound is not past the bound);
- **acceptance**: how far from exact an input or a result is taken as it is (a normal a world writes,
  the inverse kinematics, the solver, a contact that touches).

The solver's numerics (``compiler/nearest.py``) keep their relative scales beside the formulas they
serve (a row below ``1e-13 × size`` is rounding on coordinates of that size): they are part of the
algorithm, documented in docs/solver.md, not tolerances of a result. The input limits (largest number,
shortest direction, smallest solid) are in :mod:`.limits`. The contact functions' parameters (their
steps, thresholds and bounds, thesis §4.3.1) and the simulator's physics are parameters, not
tolerances: they are named where they act (``compiler/contact.py``, ``runtime/primitives.py``,
``runtime/controller.py``, ``runtime/sim.py``) and documented in docs/runtime.md.

``tests/test_tolerances.py`` fails on a small literal (at most 1e-3 in magnitude) in the package
outside this module, :mod:`.limits` and the solver's numerics.
"""

from __future__ import annotations

import math

# -- zero tests --------------------------------------------------------------------------------------

#: dimensionless (a unit vector's component, a sine, a cosine, an angle in radians, a speed fraction, a
#: volume in mm³ of a real part): a magnitude below this is zero
ZERO = 1e-12

#: rad: a rotation smaller than this has no axis (slerp and axis–angle take the identity's)
SMALL_ROTATION_RAD = 1e-9

#: relative: a polygon whose Newell normal is shorter than this times its size squared has no area
DEGENERATE_AREA = 1e-9

# -- equality ----------------------------------------------------------------------------------------

#: mm: two positions or lengths this close are one; the margin of a computed length against its bound
SAME_MM = 1e-9

#: mm for translations, and rotation-matrix entries: two poses this close are one (the models' poses
#: are compared and hashed to this)
SAME_POSE = 1e-9

#: dimensionless: two unit directions are one when their cosine is within this of 1 (or their sine below
#: it); a pitch whose sine is within it of ±1 is a gimbal lock
SAME_DIRECTION = 1e-9

#: the unit of the joint (degrees or mm as a program writes them, rad or m inside): a joint value this far
#: past a limit is at the limit
JOINT_SLACK = 1e-9

#: rad (m for prismatic joints): two consecutive waypoints of a joint path this close are one
SAME_WAYPOINT = 1e-7

#: degrees: half the last decimal a run report writes (6); a smaller angle is reported as 0
REPORT_DEG = 5e-7

# -- acceptance ---------------------------------------------------------------------------------------

#: dimensionless: a normal or a quaternion a world writes is unit (no W-warning) within this of length 1
UNIT_WRITTEN = 1e-6

#: dimensionless: an IR direction is unit within this (the IR writes 10 decimals)
UNIT_IR = 1e-9

#: relative: the points of a face lie on its plane within this times the solid's size (mm per mm)
FLAT = 1e-6

#: mm: two edges of a face chain into its loop when their ends are this close
JOIN_MM = 1e-6

#: mm and rad: the inverse kinematics reaches a target when the tool frame is this near it
IK_MM = 1e-3
IK_RAD = 1e-5

#: the damping λ² of the damped least-squares inverse kinematics, on an SE(3) error in metres and
#: radians: it keeps the steps bounded near a singularity without slowing them elsewhere
IK_DAMPING = 1e-6

#: m/s and rad/s: a part moving slower than this is at rest (one resting on a support does not
#: creep in the simulator: its contacts have friction anchors)
REST_M_S = 1e-4
REST_RAD_S = 1e-3

#: mm: a penetration this shallow between two solids is a contact, not a collision (the static checks)
TOUCH_MM = 0.2

#: degrees or radians: two angles (a turn's total against its bound) this close are one
SAME_ANGLE = 1e-9

#: a polynomial whose coefficients are all below this in magnitude is the zero polynomial (no roots)
UNDERFLOW = 1e-300

# -- contact moves (compiler/contact.py, runtime/primitives.py) -----------------------------------------

#: mm and rad (mm scaled by the motion's size): the model of a contact move satisfies every relation to this
REACHED = 1e-7

#: dimensionless: the cosine above which two planes (their normals) are one plane to slide on (1°)
SAME_PLANE_COS = math.cos(math.radians(1.0))

#: dimensionless: a unit motion slid on planes that keeps less than this of its length has nothing left
SLIDE_MIN = 1e-6

#: mm: a transform whose translation is shorter than this (half the LM's sixth decimal) and whose
#: rotation is within SAME_POSE of none is written IDENTITE
IDENTITY_MM = 5e-7

# -- the solver (docs/solver.md, "Tolerances") ----------------------------------------------------------

#: mm and rad: what the solver's own steps reach; a relation within it holds exactly
SOLVER_EXACT = 1e-9

#: mm: a relation holds when its point is this near its carrier (coordinates written with 3 decimals)...
ACCEPT_MM = 1e-2

#: rad: ... and its directions this near
ACCEPT_RAD = 1e-4

#: dimensionless: below this sine, two directions are parallel for the solver's closed forms
PARALLEL_SIN = 1e-12

#: dimensionless: the norm of a quaternion's vector part below which its rotation has no axis (the
#: solver's axis–angle of a solution)
NO_AXIS = 1e-15
