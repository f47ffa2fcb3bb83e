"""Model files of SAUVEGARDE-BASE / RESTAURATION-BASE at run time (docs/runtime.md, thesis §2.3.4): JSON, format
``lmobj-model/1``, ``{"solids": {name: {"position", "quaternion"} | null}, "held": name | null,
"groups": [[names]], "history": [entries]}``, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from lmobj.compiler.geometry import Pose

FORMAT = "lmobj-model/1"


def _pose(p):
    return None if p is None else {"position": [float(v) for v in p.t], "quaternion": [float(v) for v in p.quaternion()]}


def save(path: Path, model) -> None:
    from lmobj.compiler.files import write_atomically

    names = model.names
    obj = {"format": FORMAT,
           "solids": {names[k]: _pose(model.pose(k)) for k in sorted(names) if k != model.tool_key},
           "held": names[model.held] if model.held else None,
           "groups": [sorted(names[k] for k in g) for g in sorted(model.groups, key=sorted)],
           "history": list(model.history)}
    write_atomically(Path(path), json.dumps(obj, indent=1, sort_keys=True) + "\n")


def load(path: Path, model):
    """A copy of ``model`` with the solids' poses read from ``path``; None if there is no such file.
    Raises ``ValueError`` on a file that is not a model file."""
    try:
        obj = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"cannot read model file {path}: {e}") from e
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        raise ValueError(f"{path} is not a {FORMAT} file")
    out = model.copy()
    keys = {n: k for k, n in model.names.items()}
    for name, p in obj.get("solids", {}).items():
        k = keys.get(name)
        if k is None or k in out.attached:
            continue
        out.poses[k] = None if p is None else Pose.from_quaternion(p["quaternion"], p["position"])
    return out
