"""Packaging: the wheel holds the whole `lmobj` namespace package with its data files, and a fresh
virtual environment with only that wheel installed checks an example from outside the repository."""

from __future__ import annotations

import re
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT
from test_golden import same_up_to_rounding


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    (whl,) = out.glob("lmobj-*.whl")
    return whl


def test_wheel_contents(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in ("lmobj/grammar/lmobj.lark", "lmobj/grammar/__init__.py", "lmobj/grammar/syntax_errors.py",
                     "lmobj/compiler/cli.py", "lmobj/compiler/parse.py", "lmobj/runtime/__init__.py",
                     "lmobj/runtime/robots/lmobj_arm6.urdf", "lmobj/targets/__init__.py"):
        assert required in names, required
    assert not any(n.startswith(("tests/", "examples/", "lmobj/__init__")) for n in names)
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry_points).decode()
    assert "lmobjc = lmobj.compiler.cli:lmobjc_main" in text and "lmobj = lmobj.compiler.cli:lmobj_main" in text


def test_wheel_in_a_fresh_venv(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    # The venv sees the dependencies already installed here, so the test needs no download, but the
    # lmobj it imports must be the wheel's (checked below).
    venv.EnvBuilder(system_site_packages=True, with_pip=True).create(env_dir)
    bindir = env_dir / ("Scripts" if sys.platform == "win32" else "bin")
    py = bindir / "python"
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    r = subprocess.run([str(py), "-c", "import lmobj.compiler, lmobj.grammar; print(lmobj.compiler.__file__)"],
                       capture_output=True, text=True, cwd=outside, timeout=120)
    assert str(env_dir) in r.stdout, r.stdout + r.stderr
    example = EXAMPLES / "annexe-a" / "planifie.lmo"
    r = subprocess.run([str(bindir / "lmobjc"), "--check", str(example)], capture_output=True, text=True,
                       cwd=outside, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith(f"ok: {example}")
    # the README's main command, from the installed wheel: the LM it writes is the reviewed golden
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    main = re.findall(r"```sh\n(.*?)\n```", readme, re.S)[0]
    assert main == ("pip install . && lmobjc examples/annexe-a/simplifie.lmo -o simplifie.lm && "
                    "lmobj run examples/annexe-a/simplifie.lmo")
    (outside / "examples").symlink_to(EXAMPLES)
    _, compile_cmd, run_cmd = [c.strip().split() for c in main.split("&&")]
    r = subprocess.run([str(bindir / compile_cmd[0]), *compile_cmd[1:]], capture_output=True, text=True,
                       cwd=outside, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    golden = ROOT / "tests" / "golden" / "annexe-a" / "simplifie.lm"
    assert same_up_to_rounding(golden.read_text(encoding="utf-8"), (outside / "simplifie.lm").read_text(encoding="utf-8"))
    r = subprocess.run([str(bindir / run_cmd[0]), *run_cmd[1:]], capture_output=True, text=True, cwd=outside,
                       timeout=300)  # the installed runtime runs it headless and prints the outcome
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ran to its end" in r.stdout and "bloc: (" in r.stdout
    r = subprocess.run([str(bindir / "lmobj"), "--version"], capture_output=True, text=True, cwd=outside, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith("lmobj 0.1.0")
