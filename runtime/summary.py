"""What ``lmobj run`` tells about a run: the steps as the source's instructions, each solid's final pose
(world frame, millimetres, roll/pitch/yaw in degrees) and its errors (mm, degrees) against the run-time
model and the compiler's final model. Used by the summary of one run and by campaign reports
(:mod:`.campaign`). Nothing here imports the simulator."""

from __future__ import annotations

import math

import numpy as np

from lmobj.compiler.geometry import Pose
from lmobj.compiler.tolerances import REPORT_DEG, SAME_DIRECTION


def as_pose(p) -> Pose | None:
    """A :class:`Pose` from a report's ``{"position", "quaternion"}`` (w x y z), or a Pose, or None."""
    if p is None or isinstance(p, Pose):
        return p
    return Pose.from_quaternion(p["quaternion"], p["position"])


def rpy_deg(quaternion) -> tuple[float, float, float]:
    """Roll, pitch, yaw (degrees) of a rotation given as a quaternion (w x y z): R = Rz(yaw) Ry(pitch)
    Rx(roll), angles about the world's fixed x, y and z axes in that order."""
    R = Pose.from_quaternion(quaternion).R
    pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))
    if abs(R[2, 0]) < 1.0 - SAME_DIRECTION:
        roll = math.atan2(float(R[2, 1]), float(R[2, 2]))
        yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    else:  # pitch ±90°: roll and yaw turn about one axis; all of it is yaw
        roll = 0.0
        yaw = math.atan2(-float(R[0, 1]), float(R[1, 1]))
    return _clean(math.degrees(roll)), _clean(math.degrees(pitch)), _clean(math.degrees(yaw))


def _clean(deg: float) -> float:
    """-0.0 and -180 read as 0 and 180."""
    if abs(deg) < REPORT_DEG:
        return 0.0
    if abs(deg + 180.0) < REPORT_DEG:
        return 180.0
    return deg


def pose_error(a, b) -> tuple[float, float]:
    """(distance between the origins in mm, angle of the rotation from one to the other in degrees)."""
    a, b = as_pose(a), as_pose(b)
    cos = max(-1.0, min(1.0, (float(np.trace(a.R.T @ b.R)) - 1.0) / 2.0))
    return float(np.linalg.norm(a.t - b.t)), math.degrees(math.acos(cos))


def source_steps(report) -> tuple[int, int]:
    """(distinct source instructions that ran, executed entries): an IR node or an LM statement is one
    entry, and one instruction may give several (SAISIR: a move, the gripper, a bind) or run several
    times (in a TANTQUE). An instruction is told by where it starts (line, column)."""
    entries = report.instructions
    return len({(r.line, getattr(r, "column", None)) for r in entries}), len(entries)


def targets_of(loaded) -> dict[str, Pose] | None:
    """The compiler's final model (name -> pose), when the program has one (an LM program has none;
    a program whose end depends on the run has none either)."""
    ir = getattr(loaded, "ir", None)
    if ir is None or ir.final_model is None:
        return None
    return {name: pose for name, pose in ir.final_model if pose is not None}


def solid_errors(report, targets: dict | None) -> dict[str, dict]:
    """Per solid with a true final pose: ``{"vs_model": [mm, deg] | None, "vs_target": [mm, deg] | None}``,
    the true pose against the run-time model and against the compiler's final model."""
    out = {}
    for name in sorted(report.true_final):
        true = report.true_final[name]
        if true is None:
            continue
        model = report.model_final.get(name)
        target = (targets or {}).get(name)
        out[name] = {"vs_model": _rounded(pose_error(true, model)) if model is not None else None,
                     "vs_target": _rounded(pose_error(true, target)) if target is not None else None}
    return out


def _rounded(e: tuple[float, float]) -> list[float]:
    return [round(e[0], 6), round(e[1], 6)]


def headline(file: str, report) -> str:
    """The summary's first line: the outcome, the steps, the times."""
    instructions, nodes = source_steps(report)
    if report.input == "lm":
        steps = f"{nodes} LM statements acted on the cell"
    else:
        steps = f"{instructions} instructions ({nodes} IR nodes)"
    rtf = report.sim_time_s / report.wall_time_s if report.wall_time_s > 0 else float("inf")
    times = f"{report.sim_time_s:.2f} s simulated in {report.wall_time_s:.2f} s ({rtf:.1f}x real time)"
    if report.status == "ok":
        return f"ok: {file} ran to its end: {steps}, {times}"
    f = report.failure or {}
    where = f"line {f['line']}" if f.get("line") else "an instruction"
    return f"failed: {file} stopped at {where} ({f.get('instr') or '?'}) after {steps}, {times}"


def pose_table(report, targets: dict | None) -> list[str]:
    """Each solid's final true pose in the world frame and its errors, as aligned text lines."""
    errors = solid_errors(report, targets)
    with_target = targets is not None
    head = ["solid", "x", "y", "z", "roll", "pitch", "yaw", "vs model"] + (["vs target"] if with_target else [])
    rows = []
    for name, err in errors.items():
        p = report.true_final[name]
        row = [name, *(_fmt(v) for v in p["position"]), *(_fmt(v) for v in rpy_deg(p["quaternion"]))]
        for key in ("vs_model",) + (("vs_target",) if with_target else ()):
            e = err[key]
            row.append(f"{e[0]:.2f} mm {e[1]:.2f}°" if e is not None else "–")
        rows.append(row)
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]

    def line(cells):
        return "  " + "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))
    what = "the run-time model" + (" and the compiler's final model (target)" if with_target else "")
    return [f"final poses, world frame (mm; roll, pitch, yaw in degrees, R = Rz·Ry·Rx); errors of the true "
            f"pose against {what}:", line(head).rstrip()] + [line(r).rstrip() for r in rows]


def _fmt(v: float) -> str:
    text = f"{v:.2f}"
    return "0.00" if text == "-0.00" else text


def format_summary(file: str, report, targets: dict | None) -> str:
    return "\n".join([headline(file, report), *pose_table(report, targets)]) + "\n"
