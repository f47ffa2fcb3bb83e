"""Model files of SAUVEGARDE-BASE / RESTAURATION-BASE at run time (docs/runtime.md, thesis §2.3.4): JSON, format
``lmobj-model/1``, ``{"solids": {name: {"position", "quaternion"} | null}, "held": name | null,
"groups": [[names]], "history": [entries]}``, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from lmobj.compiler.geometry import pose_from_json, pose_to_json

FORMAT = "lmobj-model/1"




def save(path: Path, model) -> None:
    from lmobj.compiler.files import write_atomically

    names = model.names
    obj = {"format": FORMAT,
           "solids": {names[k]: pose_to_json(model.pose(k)) for k in sorted(names) if k != model.tool_key},
           "held": names[model.held] if model.held else None,
           "groups": [sorted(names[k] for k in g) for g in sorted(model.groups, key=sorted)],
           "history": list(model.history)}
    write_atomically(Path(path), json.dumps(obj, indent=1, sort_keys=True) + "\n")


def load(path: Path, model):
    """A copy of ``model`` with the solids' poses read from ``path``; None if there is no such file.
    Raises ``ValueError`` (with what is wrong) on anything else than a model file: not a regular file,
    larger than the input limit, not UTF-8 JSON, another format, a pose that is not three finite
    numbers and a non-zero quaternion of four."""
    from lmobj.compiler.files import read_bounded

    path = Path(path)
    try:
        if not path.exists():
            return None
        if not path.is_file():
            raise ValueError(f"cannot read model file {path}: not a regular file")
        obj = json.loads(read_bounded(path).decode("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"cannot read model file {path}: {e}") from e
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        raise ValueError(f"{path} is not a {FORMAT} file")
    solids = obj.get("solids", {})
    if not isinstance(solids, dict):
        raise ValueError(f"{path}: `solids` is not an object")
    out = model.copy()
    keys = {n: k for k, n in model.names.items()}
    for name, p in solids.items():
        k = keys.get(name)
        if k is None or k in out.attached:
            continue
        try:
            out.poses[k] = pose_from_json(p)
        except ValueError as e:
            raise ValueError(f"{path}: the pose of `{name}`: {e}") from None
    return out
