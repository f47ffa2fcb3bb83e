"""compiler/situations.py: one way from a world's entities (or the IR's references to them) to the solver's
relations, so that a situation solved at run time on the nominal model gives the compile-time answer."""

from __future__ import annotations

import numpy as np

from conftest import EXAMPLES
from lmobj.compiler import situations as S
from lmobj.compiler.diagnostics import Diagnostics
from lmobj.compiler.geometry import Pose, axis_angle_to_matrix
from lmobj.compiler.pipeline import load_world
from lmobj.compiler.solve import Rel, solve
from lmobj.compiler.world import Feature, Frame
from lmobj.targets import ir as ir_json

WORLD = EXAMPLES / "annexe-a" / "annexe-a.lmw"


def world():
    w = load_world(WORLD, Diagnostics())
    assert w is not None
    return w


def features(w):
    return [e for e in w.entities if isinstance(e, (Feature, Frame)) and e.kind.value in S.KINDS]


def same_geo(g, h):
    assert (g.name, g.kind, g.real, g.side) == (h.name, h.kind, h.real, h.side)
    for field in ("point", "direction", "segment", "polygon", "rotation"):
        x, y = getattr(g, field), getattr(h, field)
        assert (x is None) == (y is None), field
        if x is not None:
            np.testing.assert_allclose(x, y, atol=1e-9, err_msg=field)
    assert g.disk_radius == h.disk_radius


def test_a_reference_carries_what_the_solver_needs_also_through_the_ir_file():
    w = world()
    pose = Pose(axis_angle_to_matrix(np.array([0.0, 0.6, 0.8]), 0.7), np.array([10.0, -20.0, 30.0]))
    extents = 0
    for e in features(w):
        ref = S.entity_ref(e)
        back = ir_json._Reader({}, "x.json").entity(ir_json.entity(ref))
        for r in (ref, back):
            same_geo(S.geo(e, "mover", pose), S.geo_of_ref(r, "mover", pose))
        extents += e.kind.value != "REPERE" and (e.polygon is not None or e.segment is not None)
    assert extents >= 10  # the world's faces and edges, with their extents


def test_a_run_time_solve_on_the_nominal_model_is_the_compile_time_answer():
    # a face on the floor: the solver uses the face's polygon (rotation centres, thesis §4.4); a reference
    # without it landed 4 mm away
    w = world()
    by_name = {e.qualified: e for e in features(w)}
    mover_pose = Pose(axis_angle_to_matrix(np.array([1.0, 2.0, 3.0]) / np.sqrt(14), 0.3),
                      np.array([200.0, 40.0, 90.0]))
    fixed_pose = Pose.identity()
    movers = [e for e in by_name.values() if e.solid is not None and e.solid.name not in ("table", "coin")
              and e.kind.value in ("FACE", "ARETE")][:8]
    fixed = [by_name["coin.face-B1"], by_name["coin.face-B2"]]
    assert movers and fixed
    compared = 0
    for a in movers:
        for b in fixed:
            compile_time = solve([Rel(S.geo(a, "mover", mover_pose), S.geo(b, "fixed", fixed_pose), "r")])
            refs = [ir_json._Reader({}, "x.json").entity(ir_json.entity(S.entity_ref(x))) for x in (a, b)]
            run_time = solve([Rel(S.geo_of_ref(refs[0], "mover", mover_pose),
                                  S.geo_of_ref(refs[1], "fixed", fixed_pose), "r")])
            assert compile_time.ok == run_time.ok
            np.testing.assert_allclose(run_time.motion.pose().matrix(), compile_time.motion.pose().matrix(),
                                       atol=1e-9)
            compared += 1
    assert compared >= 4


def test_the_kind_table_is_the_one_of_the_solver_and_the_runtime():
    from lmobj.compiler import solve as solve_module
    from lmobj.compiler.lowering import context
    assert S.KINDS["FACE"] == "plane" and S.KINDS["ARETE"] == "line" and S.KINDS["REPERE"] == "frame"
    assert context.entity_ref is S.entity_ref and context.geo is S.geo
    assert not hasattr(solve_module, "_KINDS")


def test_the_executor_solves_a_reference_as_the_compiler_does():
    # runtime/executor.py builds its relations through compiler/situations.py: the same face-on-floor
    # situation lands where the compiler puts it (it landed 4 mm away when references dropped extents)
    from types import SimpleNamespace

    from lmobj.compiler import ir
    from lmobj.runtime.executor import Executor
    w = world()
    by_name = {e.qualified: e for e in features(w)}
    mover_pose = Pose(axis_angle_to_matrix(np.array([0.0, 0.0, 1.0]), 0.2), np.array([300.0, -100.0, 60.0]))
    movers = [e for e in by_name.values() if e.solid is not None and e.solid.name not in ("table", "coin")
              and e.kind.value == "FACE" and e.polygon is not None][:4]
    b = by_name["coin.face-B1"]
    poses = {movers[0].solid.name.lower(): mover_pose, b.solid.name.lower(): w.solid(b.solid.name).pose}
    fake = SimpleNamespace(model=SimpleNamespace(pose=poses.get), ctl=SimpleNamespace(current=None))
    for a in movers:
        compile_time = solve([Rel(S.geo(a, "mover", mover_pose), S.geo(b, "fixed", poses[b.solid.name.lower()]),
                                  "r")])
        run_time = solve(Executor.rels(fake, [ir.RelRef("r", S.entity_ref(a), S.entity_ref(b))]))
        np.testing.assert_allclose(run_time.motion.pose().matrix(), compile_time.motion.pose().matrix(),
                                   atol=1e-9)
