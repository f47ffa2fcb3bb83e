"""The code passes mypy with the project's configuration (pyproject.toml, [tool.mypy]): every module of
the installed package at mypy's default level, the base modules stricter (docs/design.md, "Type checking").

mypy cannot follow pyproject.toml's package-dir (``lmobj.compiler`` is the folder ``compiler/``, …): the
test builds the package as installed from links, ``lmobj/compiler -> compiler/`` and so on, in a temporary
folder, and checks it there. Its cache is in that folder too: a cold run, about 30 s on one core."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def top_packages(root: Path = ROOT) -> dict[str, Path]:
    """``lmobj.X`` -> its folder, for the top-level packages of pyproject.toml's package-dir (their
    subpackages are folders below them)."""
    dirs = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["package-dir"]
    return {name: root / folder for name, folder in dirs.items() if name.count(".") == 1}


def test_mypy_is_clean(tmp_path):
    packages = top_packages()
    (tmp_path / "lmobj").mkdir()
    for name, folder in packages.items():
        (tmp_path / "lmobj" / name.split(".")[1]).symlink_to(folder, target_is_directory=True)
    command = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "pyproject.toml"),
               "--cache-dir", str(tmp_path / ".mypy_cache"), "--namespace-packages", "--explicit-package-bases",
               "--no-pretty", "--show-error-codes"]
    for name in sorted(packages):
        command += ["-p", name]
    r = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
