"""``run(path, …)``: compile a program and execute it in a fresh PyBullet client (DIRECT, or GUI)."""

from __future__ import annotations

from pathlib import Path

from .executor import Executor, Options, Report


def connect(gui: bool = False) -> int:
    import pybullet as p

    return p.connect(p.GUI if gui else p.DIRECT)


def execute(program, world, options: Options, *, model_dir: Path | None = None, recorder=None) -> Report:
    """Run a lowered program in a new PyBullet client; the client is closed afterwards."""
    import pybullet as p

    client = connect(options.gui)
    try:
        ex = Executor(program, world, client, options, model_dir=model_dir, recorder=recorder)
        return ex.run()
    finally:
        p.disconnect(physicsClientId=client)
