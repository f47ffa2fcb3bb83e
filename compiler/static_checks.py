"""The static checks, after lowering: ``check_ir(program, world, diags, typed=None)`` on the IR (thesis
§4.3.2 for the contact moves). What holds after it: every diagnostic below has been reported at the span of
the instruction it is about; nothing in the program or the IR has changed.

It follows the IR with the nominal poses the lowering computed (``model_after`` of every motion, the
targets of ``MoveFrame``, the values of ``MoveJoints``) and the robot's joint configuration, solved
from the previous one by the same damped least-squares inverse kinematics the simulator uses
(:mod:`.arm`), through the same waypoints (:func:`.arm.joint_path`):

- **E951, reach.** Every statically known tool target — a ``MoveFrame``'s VIA poses and target (an
  absolute one, or a relative one from a known pose; the samples of the straight line of a CARTESIEN,
  guarded or fine move), where a contact, a SUPPRIMER-C or a CORRIGER leaves the tool — is reached
  within the joint limits. Joint coordinates are checked against the limits by the checker (E402).
- **E952, transfers through FIXE solids.** The transfers (REALISER-S, SAISIR's and LACHER's moves,
  REALISER-C's approach: ``MoveFrame`` and ``MoveJoints``) are swept: the gripper's collision geometry
  (the links the simulator makes collide) and the solids that move with the tool, sampled every
  ``SWEEP_STEP_MM`` of their travel along the joint path (LIBRE: the interpolation the simulator times,
  a clamped cubic spline through the waypoints) or the straight line (CARTESIEN, guarded and fine
  moves), against the components of the FIXE solids at their nominal poses, by the separating-axis
  test of :mod:`.convex`. A penetration deeper than ``TOUCH_MM`` beyond what the move starts with (a
  part resting on its support, or pressed by a contact move) is a collision. Contact moves are not
  swept: they touch by design.
- **E953, the landing point.** Where each contact relation of a REALISER-C is made — the middle of
  the moving feature (a vertex, an edge's middle, a face's centroid) at the solved pose, or for a plane
  on the mover (``plane-point``, ``plane-line``) the fixed feature's middle — lies on the bounded face
  (its polygon or disk) within the world's INCERTITUDE. The solver takes faces as unbounded planes.
- **W951, W952, plausible searches.** A contact sought along a direction within
  ``DIRECTION_MIN_DEG`` of the contact plane (its dis-max grows as 1/sin of that angle); a dis-max
  above ``DISMAX_FACTOR`` × INCERTITUDE (at least ``DISMAX_MIN_MM`` mm, ``DISMAX_MIN_DEG`` degrees for
  an imposed rotation).

Control flow: a TANTQUE body is checked once, from the model at its head (the entry joined with one
pass of the body: poses that the body changes are unknown there); a COND's clauses each from its
entry, joined after. A pose known only at run time (after a guard, a run-time solve, CORRIGER by a
sensor reading) is not checked; the configuration is then solved from the last known one.

Pinocchio is imported only when the program moves the robot; pybullet, toppra and rerun never.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import ast, codes, ir
from .diagnostics import Diagnostics
from .geometry import Pose, concat
from .tolerances import JOINT_SLACK, SAME_MM, SAME_POSE, SAME_WAYPOINT, SMALL_ROTATION_RAD, TOUCH_MM, ZERO
from .world import Kind, World

SWEEP_STEP_MM = 1.0  # mm: the largest travel of the moving geometry between two samples of a sweep
MAX_SAMPLES = 5000  # samples of one move at most
DIRECTION_MIN_DEG = 10.0  # a contact sought closer than this to its plane: W951
PARALLEL_DEG = 0.05  # ... closer than this: along it (it never meets it, E955, unless it starts on it)
DISMAX_FACTOR = 20.0  # dis-max above this many INCERTITUDE: W952
DISMAX_MIN_MM, DISMAX_MIN_DEG = 10.0, 10.0  # ... and above these


def check_ir(program: ir.Program, world: World, diags: Diagnostics, typed=None) -> None:
    """Report E951, E952, E953, W951 and W952 on a lowered program (module docstring). ``typed`` (the
    checked program) gives the contacts' features for E953, W951; without it those are skipped."""
    if not any(isinstance(n, (ir.Motion, ir.Effort)) for n in ir.walk(program.body)):
        return
    _Checker(program, world, diags, typed).run()


# -- the state followed along the program -----------------------------------------------------------

@dataclass
class _State:
    tool: Pose | None  # the tool's nominal pose
    q: np.ndarray | None  # the configuration that puts it there
    hint: np.ndarray  # the last known configuration (to solve from when ``q`` is unknown)
    poses: dict = field(default_factory=dict)  # solid name -> Pose or None (the tool excluded)

    def copy(self) -> _State:
        return _State(self.tool, self.q, self.hint, dict(self.poses))

    def join(self, other: _State) -> _State:
        same_tool = _same(self.tool, other.tool)
        q = self.q if same_tool and self.q is not None and other.q is not None and \
            np.allclose(self.q, other.q, atol=JOINT_SLACK) else None
        return _State(self.tool if same_tool else None, q, self.hint,
                      {k: (v if _same(v, other.poses.get(k)) else None) for k, v in self.poses.items()})


def _same(a: Pose | None, b: Pose | None) -> bool:
    return a is not None and b is not None and np.allclose(a.R, b.R, atol=SAME_POSE) and np.allclose(a.t, b.t, atol=SAME_POSE)


def _where(p, digits: int = 1) -> str:
    """A vector as ``(x y z)``, ``digits`` decimals, no ``-0.0``."""
    out = []
    for v in np.asarray(p, float).ravel():
        text = f"{v:.{digits}f}"
        out.append(text.lstrip("-") if float(text) == 0 else text)
    return "(" + " ".join(out) + ")"


class _Quiet:
    """Check without keeping diagnostics (the first pass over a loop body, to find its head)."""

    def __init__(self, checker):
        self.checker = checker

    def __enter__(self):
        self.saved = self.checker.diags, self.checker.quiet
        self.checker.diags, self.checker.quiet = Diagnostics(), True

    def __exit__(self, *exc):
        self.checker.diags, self.checker.quiet = self.saved
        return False


class _Checker:
    def __init__(self, program: ir.Program, world: World, diags: Diagnostics, typed):
        from .arm import Arm, gripper_pieces
        from .convex import component_piece, place, shape_piece
        from .kinematics import initial_configuration

        self.program, self.world, self.diags, self.typed = program, world, diags, typed
        self.quiet = False  # in the first pass over a loop body: only the state after it matters
        self._reached: dict = {}  # (node, start configuration, start pose) -> (waypoints, diagnostics)
        self.inc_mm, self.inc_deg = program.uncertainty
        self.arm = Arm(world.robot)
        self.tool_name = program.tool
        self.solids = {s.name: s for s in world.solids if not s.is_tool}
        self.fixed = {name for name, s in self.solids.items() if s.is_fixed}
        # moving geometry: the gripper's pieces (tool frame) and each movable solid's (solid frame)
        self.gripper = [(f"the gripper (its link `{link}`)", piece, place)
                        for link, shape, size, place in gripper_pieces(world.robot, self.arm)
                        for piece in [shape_piece(shape, size)] if piece is not None]
        self.pieces = {name: [(c.name, piece, c.pose) for c in s.components
                              for piece in [component_piece(c)] if piece is not None]
                       for name, s in self.solids.items()}
        # obstacles: the FIXE solids' components at their nominal poses, in the world
        self.obstacles = []
        for name in sorted(self.fixed):
            solid = self.solids[name]
            assert solid.pose is not None  # only the robot's tool has none
            for comp, piece, c2s in self.pieces[name]:
                c2w = concat(c2s, solid.pose)
                self.obstacles.append((name, comp, place(piece, c2w.R, c2w.t)))
        self.q0 = self.arm.from_program(initial_configuration(world))
        self.instructions = {}
        if typed is not None:
            for ins in ast.walk_instructions(typed.program.instructions):
                self.instructions[(ins.span.start, ins.span.end)] = ins

    def run(self) -> None:
        start = {name: pose for name, pose, _ in self.program.solids}
        state = _State(start.get(self.tool_name), self.q0, self.q0,
                       {name: start.get(name) for name in self.solids})
        self.start_overlap(state)
        self.block(self.program.body, state)

    def start_overlap(self, st: _State) -> None:
        """E954 when the gripper, at the start configuration, is inside a FIXE solid: no run can start."""
        if st.tool is None:
            return
        from .convex import depths

        R, t = st.tool.R[None], st.tool.t[None]
        for what, piece, place in self.gripper:
            Rp, tp = R @ place.R, np.einsum("sij,j->si", R, place.t) + t
            for solid, comp, obstacle in self.obstacles:
                depth = float(depths(piece, Rp, tp, obstacle, margin=TOUCH_MM)[0])
                if depth > TOUCH_MM:
                    self.diags.error(
                        codes.ROBOT_STARTS_INSIDE, f"the robot starts {depth:.1f} mm inside the fixed solid `{solid}`",
                        self.solids[solid].span,
                        notes=[f"{what} overlaps `{solid}`'s component `{comp}` at the start configuration, the "
                               f"tool frame at {_where(st.tool.t)} mm"],
                        help="move the solid, or start the robot elsewhere (the ROBOT's CONFIG-INITIALE)")
                    return

    # -- control flow ----------------------------------------------------------------------------
    def block(self, nodes, state: _State) -> _State:
        for n in nodes:
            state = self.node(n, state)
        return state

    def node(self, n: ir.Node, st: _State) -> _State:
        if isinstance(n, ir.While):
            # the head: the state after one quiet pass, joined with the entry. A loop met in a quiet
            # pass stops there (its own head would take a second pass, and so on for every level of
            # nesting: twice the work per level); the pass that reports runs every level once.
            with _Quiet(self):
                once = self.block(n.body, st.copy())
            head = st.join(once)
            if self.quiet:
                return head
            end = self.block(n.body, head.copy())
            return head.join(end)
        if isinstance(n, ir.Cond):
            ends = [self.block(body, st.copy()) for _, body in n.clauses]
            if not any(test is None or isinstance(test, ir.ETrue) for test, _ in n.clauses):
                ends.append(st)
            out = ends[0]
            for e in ends[1:]:
                out = out.join(e)
            return out
        if isinstance(n, ir.MoveFrame):
            return self.move_frame(n, st)
        if isinstance(n, ir.MoveJoints):
            return self.move_joints(n, st)
        if isinstance(n, ir.Contact):
            self.contact(n, st)
            return self.fine_motion(n, st, "where the contact leaves the tool")
        if isinstance(n, ir.BreakContact):
            return self.fine_motion(n, st, "where SUPPRIMER-C leaves the tool")
        if isinstance(n, ir.Correct):
            out = self.fine_motion(n, st, "where the correction leaves the tool")
            T = n.solved.transform_world if n.solved is not None else None
            for name in n.corrects:
                if name in out.poses:
                    out.poses[name] = None if T is None or out.poses[name] is None else concat(out.poses[name], T)
            return out
        if isinstance(n, ir.RuntimeSolve):
            return self.forget(n, st)
        if isinstance(n, ir.Restore):
            out = st.copy()
            for name in out.poses:
                if name not in self.fixed:
                    out.poses[name] = None
            return out
        return st

    # -- state updates ---------------------------------------------------------------------------
    def after(self, n: ir.Motion, st: _State, tool: Pose | None, q: np.ndarray | None) -> _State:
        out = st.copy()
        model = dict(n.model_after) if n.model_after is not None else {}
        out.tool = model.get(self.tool_name, tool) if n.model_after is not None else tool
        out.q = q if out.tool is not None else None
        out.hint = q if q is not None else st.hint
        for name in n.mover:
            if name in out.poses:
                out.poses[name] = model.get(name)
        return out

    def forget(self, n: ir.Motion, st: _State) -> _State:
        return self.after(n, st, None, None)

    # -- reach (E951) ----------------------------------------------------------------------------
    def reach(self, n: ir.Node, q: np.ndarray, here: Pose | None, targets: list[tuple[Pose, str]],
              straight: bool) -> list[np.ndarray] | None:
        """The joint waypoints from ``q`` (tool at ``here``) through ``targets`` ((pose, what it is)), each
        solved from the previous configuration; None, with an E951, when one cannot be reached."""
        key = (id(n), np.asarray(q, float).tobytes(), None if here is None else (here.R.tobytes(), here.t.tobytes()),
               straight)
        if key not in self._reached:  # loops pass over their bodies more than once, with the same states
            found = Diagnostics()
            saved, self.diags = self.diags, found
            try:
                self._reached[key] = (self._reach(n, q, here, targets, straight), list(found))
            finally:
                self.diags = saved
        waypoints, found = self._reached[key]
        self.diags.extend(found)
        return waypoints

    def _reach(self, n: ir.Node, q: np.ndarray, here: Pose | None, targets: list[tuple[Pose, str]],
               straight: bool) -> list[np.ndarray] | None:
        from .arm import Unreachable, joint_path

        waypoints = [q]
        for target, what in targets:
            try:
                if straight and here is not None:
                    path = joint_path(self.arm, waypoints[-1], here, [target], "CARTESIEN")
                else:
                    path = joint_path(self.arm, waypoints[-1], target, [target], "LIBRE")
            except Unreachable as e:
                along = ""
                missed = e.target if e.target is not None else target  # (the inverse kinematics names it)
                if straight and here is not None and not _same(missed, target):
                    along = (f", {float(np.linalg.norm(missed.t - here.t)):.1f} mm along the straight line to "
                             f"{what} at {_where(target.t)}")
                    what = "a pose"
                self.diags.error(
                    codes.UNREACHABLE, f"the robot cannot reach {what} within its joint limits", n.span,
                    notes=[f"the tool frame at {_where(missed.t)} mm{along}: the closest pose the inverse "
                           f"kinematics finds from the previous configuration is {e.distance_mm:.1f} mm and "
                           f"{e.angle_deg:.1f}° away"],
                    help="bring the target (or what it is relative to) within the arm's reach, or pass through a "
                         "configuration near it first (VIA, or joint coordinates)")
                return None
            waypoints += path[1:]
            here = target
        return waypoints

    # -- motions ---------------------------------------------------------------------------------
    def move_frame(self, n: ir.MoveFrame, st: _State) -> _State:
        target = n.target
        if target is None and st.tool is not None:
            assert n.relative is not None  # ir.verify: a relative transform or a target
            F = concat(n.frame_in_tool, st.tool)
            target = concat(n.frame_in_tool.inverse(), concat(n.relative, F))
        if target is None:
            return self.forget(n, st)
        straight = bool(n.guards) or n.mode == "CARTESIEN"
        goals = [(p, f"VIA pose {i + 1}") for i, p in enumerate(n.via)] + [(target, "the target")]
        waypoints = self.reach(n, st.q if st.q is not None else st.hint, st.tool, goals, straight)
        if waypoints is None:
            return self.after(n, st, target if not n.guards else None, None)
        if st.tool is not None and st.q is not None:
            if straight:
                poses = [st.tool] + [p for p, _ in goals]
                self.sweep(n, st, lambda R: _line_samples(poses, R))
            else:
                self.sweep(n, st, lambda R: self._joint_samples(waypoints, R))
        if n.guards:  # the move stops where its contact is made: the pose is known only at run time
            out = self.after(n, st, None, None)
            out.hint = waypoints[-1]
            return out
        return self.after(n, st, target, waypoints[-1])

    def move_joints(self, n: ir.MoveJoints, st: _State) -> _State:
        q = self.arm.from_program(n.values)
        if st.tool is not None and st.q is not None:
            self.sweep(n, st, lambda R: self._joint_samples([st.q, q], R))
        return self.after(n, st, self.arm.fk(q), q)

    def fine_motion(self, n: ir.Motion, st: _State, what: str) -> _State:
        """A contact, SUPPRIMER-C or CORRIGER: where it leaves the tool is reached (a straight line)."""
        model = dict(n.model_after) if n.model_after is not None else {}
        end = model.get(self.tool_name)
        if end is None or st.tool is None:
            return self.forget(n, st)
        waypoints = self.reach(n, st.q if st.q is not None else st.hint, st.tool, [(end, what)], True)
        return self.after(n, st, end, None if waypoints is None else waypoints[-1])

    # -- sweeps (E952) ---------------------------------------------------------------------------
    def _joint_samples(self, waypoints: list[np.ndarray], radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Tool poses (rotations, translations) along the joint path the simulator times (runtime/motion.py's
        ``time_path``: a clamped cubic spline through the waypoints, parametrised by cumulative joint
        distance), about ``SWEEP_STEP_MM`` of the moving geometry's travel apart."""
        pts = [np.asarray(waypoints[0], float)]
        for w in waypoints[1:]:
            if float(np.max(np.abs(w - pts[-1]))) > SAME_WAYPOINT:
                pts.append(np.asarray(w, float))
        if len(pts) == 1:
            return self.arm.fk_batch(pts)
        P = np.array(pts)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
        s /= s[-1]
        spline = clamped_spline(s, P)
        coarse = np.linspace(0.0, 1.0, 16 * (len(P) - 1) + 1)
        R, t = self.arm.fk_batch(spline(coarse))
        steps = np.maximum(1.0, np.ceil(_travels(R, t, radius) / SWEEP_STEP_MM))
        if float(steps.sum()) + 1 > MAX_SAMPLES:  # capped before the samples are made (a 1e9 mm part: 2e8)
            return self.arm.fk_batch(spline(np.linspace(0.0, 1.0, MAX_SAMPLES)))
        fine = np.concatenate([[0.0]] + [np.linspace(coarse[i], coarse[i + 1], int(k) + 1)[1:]
                                         for i, k in enumerate(steps)])
        return self.arm.fk_batch(spline(fine))

    def sweep(self, n: ir.Motion, st: _State, samples) -> None:
        """E952 when the moving geometry goes into a FIXE solid along the poses ``samples(radius)``."""
        if not self.obstacles or self.quiet:  # a diagnostic only: nothing to do in a quiet pass
            return
        assert st.tool is not None  # the callers sweep from a known pose
        moving = list(self.gripper)
        for name in n.mover:
            pose = st.poses.get(name)
            if name == self.tool_name or pose is None or name in self.fixed:
                continue
            s2tool = concat(pose, st.tool.inverse())
            moving += [(f"`{name}` (its component `{comp}`)", piece, concat(c2s, s2tool))
                       for comp, piece, c2s in self.pieces[name]]
        if not moving:
            return
        radius = max(float(np.linalg.norm(place.apply(piece.centre))) + piece.radius for _, piece, place in moving)
        R, t = samples(radius)
        from .convex import depths

        worst = None
        hits: dict[str, float] = {}
        centres = np.array([o.centre for _, _, o in self.obstacles])
        radii = np.array([o.radius for _, _, o in self.obstacles])
        for what, piece, place in moving:
            Rp = R @ place.R
            tp = np.einsum("sij,j->si", R, place.t) + t
            # broad phase for every obstacle at once: the bounding spheres along the whole move
            c = Rp @ piece.centre + tp
            gap = np.linalg.norm(c[:, None, :] - centres[None, :, :], axis=2) - radii - piece.radius
            for k in np.flatnonzero(gap.min(axis=0) < TOUCH_MM):
                solid, comp, obstacle = self.obstacles[k]
                d = depths(piece, Rp, tp, obstacle, margin=TOUCH_MM)
                excess = d - max(float(d[0]), 0.0)
                i = int(np.argmax(excess))
                if excess[i] > TOUCH_MM:
                    hits[solid] = max(hits.get(solid, 0.0), float(excess[i]))
                    if worst is None or excess[i] > worst[0]:
                        worst = (float(excess[i]), what, solid, comp, i)
        if worst is None:
            return
        depth, what, solid, comp, i = worst
        share = 100.0 * i / max(1, len(t) - 1)
        others = [f"it also goes {d:.1f} mm into `{s}`" for s, d in sorted(hits.items()) if s != solid]
        self.diags.error(
            codes.TRANSFER_THROUGH_FIXED, f"this transfer goes {depth:.1f} mm into the fixed solid `{solid}`", n.span,
            notes=[f"{what} enters `{solid}`'s component `{comp}` {share:.0f} % of the way along the move, the tool frame "
                   f"at {_where(t[i])} mm ({'the straight line' if _is_straight(n) else 'the joint path'}"
                   f" at nominal poses)"] + others,
            help="go around it: a VIA pose or configuration, or a REALISER-S to a pose clear of it first "
                 "(LIBRE moves follow the joints' interpolation, CARTESIEN ones the straight line)")

    # -- contacts (E953, W951, W952) ---------------------------------------------------------------
    def contact(self, n: ir.Contact, st: _State) -> None:
        if n.rotation is not None:
            bound = max(DISMAX_FACTOR * math.radians(self.inc_deg), math.radians(DISMAX_MIN_DEG))
            if n.dis_max > bound + SMALL_ROTATION_RAD:
                self.diags.warning(
                    codes.LARGE_DIS_MAX,
                    f"dis-max {math.degrees(n.dis_max):.1f}° is implausibly large for the world's "
                    f"INCERTITUDE of {self.inc_deg:g}°", n.span,
                    notes=[f"the contact is sought by turning up to {math.degrees(n.dis_max):.1f}° (the bound is "
                           f"{DISMAX_FACTOR:g} × INCERTITUDE, at least {DISMAX_MIN_DEG:g}°)"],
                    help="turn the mover near the contact first, so that the search covers the uncertainty only")
        else:
            bound = max(DISMAX_FACTOR * self.inc_mm, DISMAX_MIN_MM)
            if n.dis_max > bound + SAME_MM:
                self.diags.warning(
                    codes.LARGE_DIS_MAX,
                    f"dis-max {n.dis_max:.1f} mm is implausibly large for the world's INCERTITUDE of "
                    f"{self.inc_mm:g} mm", n.span,
                    notes=[f"the contact is sought over {n.dis_max:.1f} mm, twice the nominal travel to it plus "
                           f"the INCERTITUDE (the bound is {DISMAX_FACTOR:g} × INCERTITUDE, at least "
                           f"{DISMAX_MIN_MM:g} mm)"],
                    help="bring the mover within a few INCERTITUDE of the contact first (a REALISER-S to an "
                         "approach pose), or seek it along the plane's normal")
        ins = self.instructions.get((n.span.start, n.span.end)) if n.span is not None else None
        if not isinstance(ins, ast.RealiserC):
            return
        relations = self._relations(ins.contact)
        after = dict(n.model_after) if n.model_after is not None else None
        for k, (rel, a, b) in enumerate(relations):
            sides = self._sides(n, a, b)
            if sides is None:
                continue
            moving, fixed = sides
            if k == n.sought and n.rotation is None and st.tool is not None:
                self._direction(n, st, rel, moving, fixed)
            if after is not None:
                self._landing(n, st, after, rel, moving, fixed)

    def _relations(self, sit) -> list:
        while isinstance(sit, ast.SituationRef) and sit.name.key in self.typed.situations:
            sit = self.typed.situations[sit.name.key].situation
        rels = [sit] if isinstance(sit, ast.Relation) else list(getattr(sit, "relations", ()))
        out = []
        for r in rels:
            a, b = self.typed.entities.get(r.left.span), self.typed.entities.get(r.right.span)
            if a is not None and b is not None:
                out.append((r, a, b))
        return out

    def _sides(self, n: ir.Motion, a, b):
        """(the mover's feature, the other's) of a contact relation, or None."""
        def moves(e) -> bool:
            return e.solid is not None and e.solid.name in n.mover
        if moves(a) and not moves(b):
            return a, b
        if moves(b) and not moves(a):
            return b, a
        return None

    def _pose(self, e, st: _State, after: dict | None) -> Pose | None:
        """The pose of a feature's solid: after the contact for the mover's, now for the others."""
        if e.solid is None:
            return Pose.identity()
        name = e.solid.name
        if after is not None and name in after:
            return after[name]
        if e.solid.is_tool:
            return st.tool
        return st.poses.get(name)  # the model's (a CORRIGER may have moved a FIXE solid's)

    def _direction(self, n: ir.Contact, st: _State, rel, moving, fixed) -> None:
        plane = fixed if fixed.kind == Kind.FACE else moving
        pose = self._pose(plane, st, None)
        if pose is None or plane.vector is None:
            return
        normal = pose.rotate(plane.vector)
        assert st.tool is not None  # the caller checks it
        seek = st.tool.rotate(np.asarray(n.direction, float))
        angle = math.degrees(math.asin(min(1.0, abs(float(np.dot(normal, seek))))))
        if self._never_meets(n, st, rel, plane, moving if plane is fixed else fixed, normal, seek, angle):
            return
        if angle < DIRECTION_MIN_DEG:
            if angle < PARALLEL_DEG:
                how = f"parallel to the plane of `{plane.name}`"
                note = f"along {_where(seek, 3)} (world): moving along its plane, the mover never meets it"
            else:
                how = f"{angle:.1f}° from the plane of `{plane.name}`"
                note = (f"along {_where(seek, 3)} (world): an error e in the plane's position moves the contact by "
                        f"e / sin {angle:.1f}° = {1.0 / math.sin(math.radians(angle)):.1f} e along the direction")
            self.diags.warning(
                codes.CONTACT_NEARLY_PARALLEL, f"the contact {rel.span.text} is sought {how}", n.span,
                notes=[f"{note} (dis-max {n.dis_max:.1f} mm)"],
                help=f"seek the contact within {90 - DIRECTION_MIN_DEG:g}° of the plane's normal (SUIVANT along it, "
                     "or no SUIVANT: the tool axis nearest to the normal)")

    def _never_meets(self, n: ir.Contact, st: _State, rel, plane, other, normal: np.ndarray, seek: np.ndarray,
                     angle: float) -> bool:
        """E955 when the mover, farther than INCERTITUDE from the contact's plane where the primitive
        starts, moves away from it or along it: the search can only fail (no contact within dis-max)."""
        pose, other_pose = self._pose(plane, st, None), self._pose(other, st, None)
        if pose is None or other_pose is None:
            return False
        gap = float(np.dot(normal, other_pose.apply(_middle(other)[0]) - pose.apply(plane.point)))
        rate = float(np.dot(normal, seek)) * (1.0 if plane.solid is None or plane.solid.name not in n.mover else -1.0)
        if abs(gap) <= self.inc_mm + SAME_MM:
            return False
        if angle < PARALLEL_DEG:
            how = "parallel to"
        elif gap * rate > 0:
            how = "away from"
        else:
            return False
        self.diags.error(
            codes.CONTACT_SOUGHT_AWAY, f"the contact {rel.span.text} is sought along a direction {how} its plane",
            n.span, notes=[f"the mover starts {abs(gap):.1f} mm from the plane of `{plane.name}` and moves along "
                           f"{_where(seek, 3)} (world): it never meets it"],
            help="seek the contact towards its plane (SUIVANT: a direction in the tool frame), or bring the "
                 "mover to it first")
        return True

    def _landing(self, n: ir.Contact, st: _State, after: dict, rel, moving, fixed) -> None:
        face, other = (fixed, moving) if fixed.kind == Kind.FACE else (moving, fixed)
        pf, po = self._pose(face, st, after), self._pose(other, st, after)
        if pf is None or po is None or face.vector is None:
            return
        if face.polygon is None and face.disk_radius is None:
            return  # a face without extent: its plane
        point, what = _middle(other)
        p = po.apply(point)
        normal = pf.rotate(face.vector)
        p = p - float(np.dot(p - pf.apply(face.point), normal)) * normal
        if face.polygon is not None:
            off = polygon_distance(p, pf.apply(face.polygon), normal)
        else:
            off = max(0.0, float(np.linalg.norm(p - pf.apply(face.point))) - face.disk_radius)
        if off > self.inc_mm + SAME_MM:
            self.diags.error(
                codes.CONTACT_OFF_FACE,
                f"the contact {rel.span.text} is made {off:.1f} mm off the face `{face.name}`", n.span,
                notes=[f"{what} of `{other.name}` lands at {_where(p)} mm on the plane of `{face.name}`, outside its "
                       f"{'polygon' if face.polygon is not None else 'disk'} by more than the INCERTITUDE of "
                       f"{self.inc_mm:g} mm: the solver takes the face as its unbounded plane"],
                help=(f"bring the mover over `{face.name}` first" if face is fixed else
                      f"bring `{face.name}` over `{other.name}` first") +
                     ", or make the contact with a face that is there")


def _is_straight(n: ir.Node) -> bool:
    return isinstance(n, ir.MoveFrame) and (bool(n.guards) or n.mode == "CARTESIEN")


def _middle(e) -> tuple[np.ndarray, str]:
    """A feature's middle, in its solid's frame: a face's centroid, an edge's middle, a point."""
    if e.kind == Kind.FACE and e.polygon is not None:
        return polygon_centroid(e.polygon), "the centroid"
    if e.kind == Kind.ARETE and e.segment is not None:
        return np.mean(e.segment, axis=0), "the middle"
    return np.asarray(e.point, float), "the centre" if e.kind == Kind.FACE else "the point"


def polygon_centroid(poly) -> np.ndarray:
    """The area centroid of a planar polygon (its vertex mean when degenerate)."""
    poly = np.asarray(poly, float)
    ref = poly[0]
    area, acc = 0.0, np.zeros(3)
    normal = np.zeros(3)
    for i in range(1, len(poly) - 1):
        normal += np.cross(poly[i] - ref, poly[i + 1] - ref)
    nn = float(np.linalg.norm(normal))
    if nn < ZERO:
        return poly.mean(axis=0)
    normal /= nn
    for i in range(1, len(poly) - 1):
        a = float(np.dot(np.cross(poly[i] - ref, poly[i + 1] - ref), normal)) / 2.0
        area += a
        acc += a * (ref + poly[i] + poly[i + 1]) / 3.0
    return acc / area if abs(area) > ZERO else poly.mean(axis=0)


def polygon_distance(p, poly, normal) -> float:
    """How far the point ``p`` (on the polygon's plane) is from the polygon: 0 inside."""
    poly = np.asarray(poly, float)
    u = poly[1] - poly[0] if np.linalg.norm(poly[1] - poly[0]) > ZERO else np.cross(normal, [1.0, 0.0, 0.0])
    u = u / np.linalg.norm(u)
    v = np.cross(normal, u)
    xy = np.stack([(poly - poly[0]) @ u, (poly - poly[0]) @ v], axis=1)
    x, y = float(np.dot(p - poly[0], u)), float(np.dot(p - poly[0], v))
    inside = False
    best = math.inf
    for i in range(len(xy)):
        (x1, y1), (x2, y2) = xy[i], xy[(i + 1) % len(xy)]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
        d = np.array([x2 - x1, y2 - y1])
        L = float(np.dot(d, d))
        s = 0.0 if L < SAME_MM ** 2 else min(1.0, max(0.0, ((x - x1) * d[0] + (y - y1) * d[1]) / L))
        best = min(best, math.hypot(x - x1 - s * d[0], y - y1 - s * d[1]))
    return 0.0 if inside else best


def _travel(a: Pose, b: Pose, radius: float) -> float:
    """A bound on how far a point within ``radius`` of the tool frame moves from ``a`` to ``b``."""
    cos = max(-1.0, min(1.0, (float(np.trace(a.R.T @ b.R)) - 1.0) / 2.0))
    return float(np.linalg.norm(b.t - a.t)) + radius * math.acos(cos)


def _travels(R: np.ndarray, t: np.ndarray, radius: float) -> np.ndarray:
    """``_travel`` between consecutive poses of arrays of rotations and translations."""
    cos = (np.einsum("sij,sij->s", R[:-1], R[1:]) - 1.0) / 2.0
    return np.linalg.norm(np.diff(t, axis=0), axis=1) + radius * np.arccos(np.clip(cos, -1.0, 1.0))


def _line_samples(poses: list[Pose], radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Tool poses (rotations, translations) along the straight lines through ``poses`` (positions
    interpolated linearly, orientations by slerp, as :func:`.arm.slerp_poses`), ``SWEEP_STEP_MM`` of
    travel apart."""
    Rs, ts = [poses[0].R[None]], [poses[0].t[None]]
    for a, b in zip(poses, poses[1:]):
        k = min(MAX_SAMPLES, max(1, math.ceil(_travel(a, b, radius) / SWEEP_STEP_MM)))
        s = np.arange(1, k + 1) / k
        qa, qb = a.quaternion(), b.quaternion()
        if float(np.dot(qa, qb)) < 0:
            qb = -qb
        theta = math.acos(min(1.0, float(np.dot(qa, qb))))
        if theta < SMALL_ROTATION_RAD:
            q = np.repeat(qa[None], k, axis=0)
        else:
            q = (np.sin((1 - s) * theta)[:, None] * qa + np.sin(s * theta)[:, None] * qb) / math.sin(theta)
        Rs.append(_quaternion_matrices(q))
        ts.append((1 - s)[:, None] * a.t + s[:, None] * b.t)
    return np.concatenate(Rs), np.concatenate(ts)


def _quaternion_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (S, 3, 3) of unit-normalised quaternions (S, 4), (w, x, y, z)."""
    q = q / np.linalg.norm(q, axis=1)[:, None]
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)], axis=1)


def clamped_spline(s: np.ndarray, y: np.ndarray):
    """The cubic spline through ``(s_i, y_i)`` with zero slope at both ends (what
    ``scipy.interpolate.CubicSpline(s, y, bc_type="clamped")`` computes, toppra's interpolation), as a
    function of an array of parameters."""
    s, y = np.asarray(s, float), np.asarray(y, float)
    n = len(s) - 1
    h = np.diff(s)
    A = np.zeros((n + 1, n + 1))
    rhs = np.zeros((n + 1,) + y.shape[1:])
    A[0, 0] = A[n, n] = 1.0
    for i in range(1, n):
        A[i, i - 1], A[i, i], A[i, i + 1] = 1.0 / h[i - 1], 2.0 * (1.0 / h[i - 1] + 1.0 / h[i]), 1.0 / h[i]
        rhs[i] = 3.0 * ((y[i] - y[i - 1]) / h[i - 1] ** 2 + (y[i + 1] - y[i]) / h[i] ** 2)
    m = np.linalg.solve(A, rhs)

    def f(x):
        x = np.asarray(x, float)
        i = np.clip(np.searchsorted(s, x, side="right") - 1, 0, n - 1)
        t = ((x - s[i]) / h[i])[:, None]
        hh = h[i][:, None]
        return ((2 * t ** 3 - 3 * t ** 2 + 1) * y[i] + (t ** 3 - 2 * t ** 2 + t) * hh * m[i]
                + (-2 * t ** 3 + 3 * t ** 2) * y[i + 1] + (t ** 3 - t ** 2) * hh * m[i + 1])
    return f
