"""Robot descriptions: which URDF, its arm joints and their limits (read with yourdfpy).

``resolve_urdf(spec, base_dir)`` turns a world's ``(URDF "…")`` into a file: ``builtin:lmobj-arm6`` (the
default, shipped in ``lmobj.runtime``), ``pybullet_data:PATH`` (a file of PyBullet's data package) or a
path relative to the world file.

``describe_robot(path, tool_link)`` reads the URDF with yourdfpy and returns the *arm joints*: the
movable joints on the chain from the root link to the tool link, in order — a program's joint
coordinates ``(θ1 … θn)`` give one angle per arm joint (gripper fingers are not on that chain).
yourdfpy is imported only here and only when a check needs joint limits; the extracted description is
cached on disk keyed by the URDF's content hash (``$LMOBJ_CACHE_DIR``, default ``~/.cache/lmobj``;
``LMOBJ_NO_CACHE=1`` turns the cache off), since importing yourdfpy costs about a second.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

BUILTIN_ROBOTS = {"lmobj-arm6": ("lmobj_arm6.urdf", "tool0")}
DEFAULT_URDF = "builtin:lmobj-arm6"
_CACHE_FORMAT = 2  # 2: limits are checked finite


class RobotError(Exception):
    """The URDF cannot be found, read, or has no usable chain; the message says why."""


@dataclass(frozen=True)
class Joint:
    name: str
    type: str  # revolute | continuous | prismatic
    lower: float  # degrees (mm for prismatic)
    upper: float
    velocity: float  # rad/s (m/s for prismatic)
    effort: float


@dataclass(frozen=True)
class RobotDescription:
    urdf: str  # absolute path
    tool_link: str
    root_link: str
    arm_joints: tuple[Joint, ...]

    @property
    def dof(self) -> int:
        return len(self.arm_joints)


def resolve_urdf(spec: str, base_dir: Path, roots: tuple = ()) -> tuple[Path, str | None]:
    """(path, default tool link) of a URDF reference; raises :class:`RobotError`. A path must be a file a
    world may name, in one of ``roots`` (default: ``base_dir``) — :func:`.files.named_file_problem`."""
    if spec.startswith("builtin:"):
        name = spec[len("builtin:"):]
        if name not in BUILTIN_ROBOTS:
            raise RobotError(f"no built-in robot `{name}` (known: {', '.join(sorted(BUILTIN_ROBOTS))})")
        filename, tool = BUILTIN_ROBOTS[name]
        return Path(str(resources.files("lmobj.runtime").joinpath("robots", filename))), tool
    if spec.startswith("pybullet_data:"):
        try:
            import pybullet_data  # a data-only module: it does not import pybullet
        except ImportError as e:  # pragma: no cover - pybullet is a dependency
            raise RobotError("pybullet_data is not installed") from e
        path = Path(pybullet_data.getDataPath()) / spec[len("pybullet_data:"):]
    else:
        from .files import named_file_problem

        problem = named_file_problem(base_dir / spec, roots or (base_dir,))
        if problem is not None and problem != "not found":
            raise RobotError(f"URDF file `{spec}`: {problem}".replace("\0", "\\0"))
        path = (base_dir / spec).resolve()
    if not path.is_file():
        raise RobotError(f"URDF file `{path}` not found")
    return path, None


def _cache_dir() -> Path | None:
    if os.environ.get("LMOBJ_NO_CACHE"):
        return None
    root = os.environ.get("LMOBJ_CACHE_DIR")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "lmobj"


def describe_robot(path: Path, tool_link: str | None) -> RobotDescription:
    """The arm joints of ``path`` up to ``tool_link`` (default: the end of the longest chain)."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise RobotError(f"cannot read URDF `{path}`: {e.strerror}") from e
    key = hashlib.sha256(data + b"\0" + (tool_link or "").encode()).hexdigest()[:24]
    cache = _cache_dir()
    cached = cache / f"urdf-{key}.json" if cache else None
    if cached is not None and cached.is_file():
        try:
            obj = json.loads(cached.read_text())
            if obj.get("format") == _CACHE_FORMAT:
                return RobotDescription(str(path), obj["tool_link"], obj["root_link"],
                                        tuple(Joint(**j) for j in obj["arm_joints"]))
        except (OSError, ValueError, KeyError, TypeError):
            pass
    desc = _describe_with_yourdfpy(path, tool_link)
    if cached is not None:
        _write_cache(cached, {"format": _CACHE_FORMAT, "tool_link": desc.tool_link, "root_link": desc.root_link,
                              "arm_joints": [asdict(j) for j in desc.arm_joints]})
    return desc


def _write_cache(path: Path, obj: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".urdf-", suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f)
        os.replace(tmp, path)
    except OSError:
        pass  # a cache that cannot be written only costs time


def _limit(value, what: str, joint: str, path: Path) -> float | None:
    """A joint limit as a finite float (None when the URDF gives none); RobotError when it is not a number."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise RobotError(f"joint `{joint}` of `{path}` has a {what} that is not a number: {value!r}") from None
    if not math.isfinite(v):
        raise RobotError(f"joint `{joint}` of `{path}` has a {what} that is not finite ({v})")
    return v


def _describe_with_yourdfpy(path: Path, tool_link: str | None) -> RobotDescription:
    import xml.etree.ElementTree as ET

    import yourdfpy

    try:  # yourdfpy's parser recovers from broken XML: a truncated file would lose links silently
        ET.parse(str(path))
    except ET.ParseError as e:
        raise RobotError(f"URDF `{path}` is not well-formed XML ({e})") from None
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, build_collision_scene_graph=False,
                                  load_meshes=False, load_collision_meshes=False)
    except Exception as e:  # yourdfpy raises many kinds of errors on malformed files
        raise RobotError(f"cannot read URDF `{path}`: {e}") from e
    joints = list(urdf.robot.joints)
    parent_joint = {j.child: j for j in joints}
    links = [link.name for link in urdf.robot.links]
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise RobotError(f"URDF `{path}` has {len(roots)} root links; expected one tree")
    if tool_link is None:
        def depth(link: str) -> int:
            n = 0
            while link in parent_joint:
                link = parent_joint[link].parent
                n += 1
            return n
        tool_link = max(sorted(links), key=depth)
    if tool_link not in links:
        raise RobotError(f"URDF `{path}` has no link `{tool_link}`")
    chain = []
    link = tool_link
    while link in parent_joint:
        j = parent_joint[link]
        chain.append(j)
        link = j.parent
    chain.reverse()
    arm = []
    for j in chain:
        if j.type == "fixed":
            continue
        if j.type not in ("revolute", "continuous", "prismatic"):
            raise RobotError(f"joint `{j.name}` of `{path}` is of type {j.type}; only revolute, continuous "
                             "and prismatic joints are supported")
        limit = j.limit
        lo = _limit(limit.lower, "lower limit", j.name, path) if limit is not None else None
        hi = _limit(limit.upper, "upper limit", j.name, path) if limit is not None else None
        velocity = _limit(limit.velocity, "velocity limit", j.name, path) if limit is not None else None
        effort = _limit(limit.effort, "effort limit", j.name, path) if limit is not None else None
        if j.type == "continuous" or lo is None or hi is None:
            lower, upper = -math.inf, math.inf
        else:
            lower, upper = lo, hi
            if lower > upper:
                raise RobotError(f"joint `{j.name}` of `{path}` has a lower limit above its upper limit "
                                 f"({lower:g} > {upper:g})")
        if j.type != "prismatic":
            lower, upper = math.degrees(lower), math.degrees(upper)
        else:
            lower, upper = lower * 1000.0, upper * 1000.0
        arm.append(Joint(j.name, j.type, lower, upper, math.inf if velocity is None else velocity,
                         math.inf if effort is None else effort))
    if not arm:
        raise RobotError(f"URDF `{path}` has no movable joint between `{roots[0]}` and `{tool_link}`")
    return RobotDescription(str(path), tool_link, roots[0], tuple(arm))
