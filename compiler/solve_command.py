"""`lmobj solve`: one situation against a world, outside any program.

The mover is ``--mover``'s solid; by default the robot's tool when the situation names one of its
features, else the only movable solid the situation names. Solids start where the world puts them; the
tool where the robot's start configuration puts it (forward kinematics, :mod:`.kinematics`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import ast, codes
from .diagnostics import Diagnostic, Diagnostics, Label, internal_error
from .parse import parse_situation
from .pipeline import load_world
from .situations import relations_of
from .solve import Solution, solution_json, solve
from .source import SourceFile, Span
from .world import RELATABLE, Kind, Solid


@dataclass
class Outcome:
    diagnostics: list[Diagnostic] = field(default_factory=list)
    result: dict | None = None  # the JSON of the solution
    text: str = ""  # the same, for people
    ok: bool = False
    internal_error: bool = False


def solve_situation(world_path: Path, text: str, *, mover: str | None = None, method: str = "auto") -> Outcome:
    out = Outcome()
    diags = Diagnostics()
    try:
        _solve(world_path, text, mover, method, diags, out)
    except Exception as e:  # noqa: BLE001 - a bug: E999, never a traceback
        diags.items.append(internal_error(e, "solving"))
        out.internal_error = True
    out.diagnostics = diags.sorted()
    out.ok = out.ok and not diags.has_errors
    return out


def _solve(world_path: Path, text: str, mover_name: str | None, method: str, diags: Diagnostics,
           out: Outcome) -> None:
    world = load_world(world_path, diags)
    if world is None or diags.has_errors:
        return
    source = SourceFile.from_text("<situation>", text)
    sit = parse_situation(source, diags)
    if sit is None:
        return
    if not isinstance(sit, (ast.Relation, ast.RelationList)):
        diags.error(codes.SITUATION_FORM_NOT_ALLOWED,
                    "`lmobj solve` solves relations: `(a SUR b)` or `((a SUR b) (c SUR d))`", sit.span)
        return
    relations = [sit] if isinstance(sit, ast.Relation) else list(sit.relations)
    mover = _mover(world, relations, mover_name, source, diags)
    if mover is None:
        return
    poses = _poses(world, mover)
    rels = relations_of(sit, world, frozenset({mover.path[0]}), poses, diags)
    if rels is None:
        return
    sol = solve(rels, method)
    out.result = solution_json(sol, rels, [mover.name])
    out.text = _human(sol, mover.name)
    out.ok = sol.ok
    if not sol.ok:
        _report_failure(sol, method, sit.span, relations, diags)


def _mover(world, relations, name: str | None, source: SourceFile, diags: Diagnostics) -> Solid | None:
    if name is not None:
        solid = world.resolve(ast.Name(name, span=Span(source, 0, len(source.text))), frozenset({Kind.SOLIDE}),
                              diags, "a solid")
        if solid is not None and solid.is_fixed:
            diags.error(codes.GRASPING_FIXED_SOLID, f"`{name}` is FIXE: it cannot be the mover", None)
            return None
        return solid
    owners = []
    for r in relations:
        for n in (r.left, r.right):
            e = world.resolve(n, RELATABLE, diags, "a face, edge, vertex, plane, line, point, axis or frame")
            if e is not None and e.solid is not None:
                owners.append(e.solid)
    if diags.has_errors:
        return None
    if any(s.is_tool for s in owners):
        return world.robot.tool
    movable = sorted({s.name: s for s in owners if not s.is_fixed}.values(), key=lambda s: s.name)
    if len(movable) == 1:
        return movable[0]
    diags.error(codes.GRASPED_OBJECT_UNKNOWN, "which solid moves?" if not movable else
                "the situation names several movable solids: " + ", ".join(f"`{s.name}`" for s in movable),
                Span(source, 0, len(source.text)), help="give it with --mover SOLID")
    return None


def _poses(world, mover: Solid) -> dict:
    from .geometry import Pose

    poses = {None: Pose.identity()}
    for s in world.solids:
        if s.is_tool:
            continue
        poses[s.path[0]] = s.pose
    tool = world.robot.tool

    class _Lazy(dict):  # the tool's pose costs forward kinematics: compute it only if it is used
        def __missing__(self, key):
            if key != tool.path[0]:
                raise KeyError(key)
            from .kinematics import initial_configuration, tool_pose
            value = tool_pose(world.robot, initial_configuration(world))
            self[key] = value
            return value
    return _Lazy(poses)


def _fmt(v) -> str:
    return "(" + " ".join(f"{x:.6g}" for x in np.asarray(v)) + ")"


def _human(sol: Solution, mover: str) -> str:
    m = sol.motion
    axis, angle = m.axis_angle()
    lines = [f"mover: {mover}", f"method: {sol.method}" + ("" if sol.ok else " (no solution)")]
    if angle > 0:
        lines.append(f"rotation: {np.degrees(angle):.6g}° about {_fmt(axis)} through {_fmt(m.C)}")
    else:
        lines.append("rotation: none")
    lines.append(f"translation: {_fmt(m.t)} mm")
    lines.append("residuals:")
    lines += [f"  {r.relation}: {r.distance:.3g} mm, {r.angle:.3g} rad" for r in sol.residuals]
    lines.append(f"degrees of freedom left: {sol.dof_left}")
    lines += [f"warning: {w}" for w in sol.warnings]
    return "\n".join(lines) + "\n"


def _report_failure(sol: Solution, method: str, span: Span, relations, diags: Diagnostics) -> None:
    spans = {r.span.text: r.span for r in relations}
    labels = [Label(spans[r.relation], f"off by {r.distance:.3g} mm and {r.angle:.3g} rad")
              for r in sol.residuals if not r.ok and r.relation in spans]
    if method in ("auto", "global") or sol.method == "global":
        diags.error(codes.INCONSISTENT_SITUATION,
                    "no motion satisfies every relation of this situation", span, labels=labels,
                    notes=["the residuals are those of the motion that comes nearest"])
    else:
        diags.error(codes.SOLVER_NO_SOLUTION,
                    f"the {sol.method} method finds no solution: {sol.failure}", span, labels=labels,
                    help="`--solver auto` (the default) tries the other methods")
