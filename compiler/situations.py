"""Situations, from a world's entities or from the IR's references to them, to the solver's relations.

The one place that knows how a world entity becomes a solver entity (:class:`.solve.Geo`): the kind table
(a face or a plane is a plane, an edge or a line a line, an axis an axis, a vertex or a point a point, a
frame a frame — thesis §3.5's relation types), the extents the solver's rotation centres need (an edge's
segment, a face's polygon or disk: thesis §4.4), and which side of a relation moves. Check, lower,
`lmobj solve` and the run-time executor all build their relations here, so that a situation solved at run
time on the nominal model (an :class:`.ir.EntityRef` carries the same extents) gives the compile-time answer.
:mod:`.solve` keeps only the mathematics; the runtime reaches it through this module (``solve``,
``relation_residual``, ``Geo``, ``Rel`` are re-exported), so that it depends on the compiler through the
IR, the world model and the situations.
"""

from __future__ import annotations

import numpy as np

from . import codes, ir
from .geometry import Pose
from .solve import Geo, Rel, relation_residual, solve

__all__ = ["KINDS", "Geo", "Rel", "entity_ref", "geo", "geo_of_ref", "relation_residual", "relations_of",
           "relations_of_refs", "solve"]

#: a world entity's kind -> the solver's (and the IR's) kind
KINDS = {"SOMMET": "point", "POINT": "point", "ARETE": "line", "DROITE": "line", "AXE": "axis",
         "FACE": "plane", "PLAN": "plane", "REPERE": "frame"}


def geo(entity, side: str, owner2world: Pose) -> Geo:
    """A world entity (a Feature or a Frame of :mod:`.world`) in world coordinates."""
    kind = KINDS[entity.kind.value]
    if kind == "frame":
        frame2world = Pose(owner2world.R @ entity.pose.R, owner2world.apply(entity.pose.t))
        return Geo(entity.qualified, "frame", False, side, frame2world.t, rotation=frame2world.R)
    return Geo(entity.qualified, kind, entity.real, side, owner2world.apply(entity.point),
               None if entity.vector is None else owner2world.rotate(entity.vector),
               None if entity.segment is None else owner2world.apply(entity.segment),
               None if entity.polygon is None else owner2world.apply(entity.polygon),
               entity.disk_radius)


def entity_ref(e) -> ir.EntityRef:
    """The IR's reference to a world entity, in its solid's frame, with everything :func:`geo_of_ref`
    needs to give :func:`geo`'s answer (a vector, VECTEUR, is only a direction)."""
    from .world import Feature, Frame

    solid = e.solid.name if e.solid is not None else None
    if isinstance(e, Frame):
        return ir.EntityRef(e.qualified, solid, "frame", False, e.pose.t, None, e.pose.quaternion())
    if isinstance(e, Feature):
        return ir.EntityRef(e.qualified, solid, KINDS[e.kind.value], e.real, e.point, e.vector,
                            segment=e.segment, polygon=e.polygon, disk_radius=e.disk_radius)
    return ir.EntityRef(e.qualified, solid, "vector", False, np.zeros(3), e.value)


def geo_of_ref(ref: ir.EntityRef, side: str, owner2world: Pose) -> Geo:
    """An IR entity reference in world coordinates, its solid at ``owner2world`` (as :func:`geo`)."""
    if ref.kind == "frame":
        assert ref.quaternion is not None  # a frame's orientation (the IR reader requires it)
        frame = Pose.from_quaternion(ref.quaternion)
        return Geo(ref.name, "frame", False, side, owner2world.apply(ref.point),
                   rotation=owner2world.R @ frame.R)
    return Geo(ref.name, ref.kind, ref.real, side, owner2world.apply(ref.point),
               None if ref.direction is None else owner2world.rotate(ref.direction),
               None if ref.segment is None else owner2world.apply(ref.segment),
               None if ref.polygon is None else owner2world.apply(ref.polygon),
               ref.disk_radius)


def relations_of_refs(refs, pose_of) -> list[Rel]:
    """The relations of IR RelRefs (mover side first), each solid at ``pose_of(solid name or None)``."""
    return [Rel(geo_of_ref(r.a, "mover", pose_of(r.a.solid)), geo_of_ref(r.b, "fixed", pose_of(r.b.solid)), r.text)
            for r in refs]


def relations_of(situation, world, mover: frozenset, poses: dict, diags) -> list[Rel] | None:
    """The relations of an AST situation (a relation or a list of them) against ``world``, the mover
    being the solids whose keys are ``mover``; ``poses`` maps a solid key (None: the world) to its pose.
    Reports unknown names and relations without exactly one moving side; None if there were any."""
    from . import ast
    from .world import RELATABLE

    relations = [situation] if isinstance(situation, ast.Relation) else list(situation.relations)
    out = []
    ok = True
    for r in relations:
        ents = [world.resolve(n, RELATABLE, diags, "a face, edge, vertex, plane, line, point, axis or frame")
                for n in (r.left, r.right)]
        if None in ents:
            ok = False
            continue
        keys = [e.solid.path[0] if e.solid is not None else None for e in ents]
        moving = [k in mover for k in keys]
        if moving[0] == moving[1]:
            what = "both move" if moving[0] else "neither moves"
            diags.error(codes.BOTH_SIDES_MOVE if moving[0] else codes.NEITHER_SIDE_MOVES,
                        f"in `{r.span.text}`, {what} with the mover", r.span,
                        help="one side of a relation belongs to the mover, the other to the rest of the world")
            ok = False
            continue
        if (ents[0].kind.value == "REPERE") != (ents[1].kind.value == "REPERE"):
            diags.error(codes.FRAME_TO_NON_FRAME,
                        f"`{r.span.text}` relates a frame to something that is not a frame", r.span)
            ok = False
            continue
        m, f = (0, 1) if moving[0] else (1, 0)
        out.append(Rel(geo(ents[m], "mover", poses[keys[m]]), geo(ents[f], "fixed", poses[keys[f]]),
                       r.span.text, r.span))
    return out if ok else None
