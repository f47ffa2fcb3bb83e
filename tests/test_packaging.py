"""Packaging: the wheel holds the whole `lmobj` namespace package with its data files, and a fresh
virtual environment with only that wheel installed checks an example from outside the repository."""

from __future__ import annotations

import re
import site
import subprocess
import sys
import sysconfig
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


def _site_dirs() -> list[str]:
    """The folders the interpreter running the tests imports its installed packages from: its own
    site-packages (a venv's, or the global one), the base interpreter's when a venv includes it, the
    user's site-packages when it is enabled."""
    dirs = [*site.getsitepackages(), sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    if site.ENABLE_USER_SITE:
        dirs.append(site.getusersitepackages())
    return [d for d in dict.fromkeys(dirs) if Path(d).is_dir()]


#: Run at start-up of the nested venv (a `.pth` file's `import` line): adds the folders above to its
#: `sys.path` after its own site-packages, with the `.pth` files they hold (pin's `cmeel.pth` puts
#: Pinocchio on the path), except those of an `lmobj` installed there (an editable install would make
#: the checkout importable and hide a module missing from the wheel).
_DEPS_MODULE = """\
import os, sys

def _add(dirs):
    for d in dirs:
        if d in sys.path:
            continue
        sys.path.append(d)
        for name in sorted(os.listdir(d)):
            if not name.endswith(".pth") or name.startswith(("__editable__.lmobj-", "lmobj")):
                continue
            with open(os.path.join(d, name), encoding="utf-8") as f:
                for line in f:
                    line = line.rstrip()
                    if line.startswith(("import ", "import\\t")):
                        exec(line)
                    elif line and not line.startswith("#"):
                        p = os.path.join(d, line)
                        if os.path.exists(p) and p not in sys.path:
                            sys.path.append(p)

_add(%r)
"""


def _venv_seeing_our_dependencies(env_dir: Path) -> Path:
    """A new venv (no system site-packages) that imports the dependencies installed for the interpreter
    running the tests, whether that is a venv or a global install, so that nothing is downloaded; its
    `python`."""
    venv.EnvBuilder(system_site_packages=False, with_pip=True).create(env_dir)
    py = env_dir / ("Scripts" if sys.platform == "win32" else "bin") / "python"
    purelib = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, timeout=60, check=True).stdout.strip()
    (Path(purelib) / "_lmobj_test_deps.py").write_text(_DEPS_MODULE % (_site_dirs(),), encoding="utf-8")
    (Path(purelib) / "_lmobj_test_deps.pth").write_text("import _lmobj_test_deps\n", encoding="utf-8")
    return py


@pytest.mark.slow  # a venv and a pip install: CI's second step
def test_wheel_in_a_fresh_venv(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    # The venv sees the dependencies already installed here, so the test needs no download, but the
    # lmobj it imports must be the wheel's, every module of it (checked below).
    py = _venv_seeing_our_dependencies(env_dir)
    bindir = py.parent
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    # Every module of the wheel imports from the wheel. (lmobj's namespace may also span other folders on
    # the path, such as the empty `lmobj/` that uninstalling a regular install leaves: any module found
    # there instead of in the wheel fails this.)
    modules = sorted(n[:-3].replace("/", ".").removesuffix(".__init__")
                     for n in zipfile.ZipFile(wheel).namelist()
                     if n.startswith("lmobj/") and n.endswith(".py") and not n.endswith("__main__.py"))
    assert "lmobj.compiler.files" in modules and "lmobj.runtime.cli" in modules
    imports = ("import importlib, sys, lark, pinocchio, pybullet, rerun, toppra, yourdfpy\n"
               f"for name in {modules!r}:\n"
               "    print(name, importlib.import_module(name).__file__)\n"
               "print('lmobj', *__import__('lmobj').__path__[:1])\n")
    r = subprocess.run([str(py), "-c", imports], capture_output=True, text=True, cwd=outside, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    found = dict(line.split(" ", 1) for line in r.stdout.splitlines())
    assert sorted(found) == sorted(modules + ["lmobj"]), r.stdout + r.stderr
    elsewhere = {n: f for n, f in found.items() if not f.startswith(str(env_dir))}
    assert not elsewhere, elsewhere
    example = EXAMPLES / "annexe-a" / "planifie.lmo"
    r = subprocess.run([str(bindir / "lmobjc"), "--check", str(example)], capture_output=True, text=True,
                       cwd=outside, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout.startswith(f"ok: {example}")
    # the README's main command, from the installed wheel: the LM it writes is the reviewed golden
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    main = re.findall(r"```sh\n(.*?)\n```", readme, re.S)[0]
    assert main == "pip install . && lmobjc examples/annexe-a/simplifie.lmo -o simplifie.lm && lmobj run simplifie.lm"
    (outside / "examples").symlink_to(EXAMPLES)
    _, compile_cmd, run_cmd = [c.strip().split() for c in main.split("&&")]
    r = subprocess.run([str(bindir / compile_cmd[0]), *compile_cmd[1:]], capture_output=True, text=True,
                       cwd=outside, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    golden = ROOT / "tests" / "golden" / "annexe-a" / "simplifie.lm"
    written = (outside / "simplifie.lm").read_text(encoding="utf-8")
    # the world it names is relative to where the LM went (the golden's is relative to the program)
    assert "\nMONDE 'examples/annexe-a/annexe-a.lmw' ;\n" in written
    assert same_up_to_rounding(golden.read_text(encoding="utf-8").replace("MONDE 'annexe-a.lmw'",
                                                                         "MONDE 'examples/annexe-a/annexe-a.lmw'"),
                               written)
    r = subprocess.run([str(bindir / run_cmd[0]), *run_cmd[1:]], capture_output=True, text=True, cwd=outside,
                       timeout=300)  # the installed runtime runs it headless and prints the outcome
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ran to its end" in r.stdout and re.search(r"^  bloc +\d", r.stdout, re.M), r.stdout  # its pose
    r = subprocess.run([str(bindir / "lmobj"), "--version"], capture_output=True, text=True, cwd=outside, timeout=60)
    assert r.returncode == 0 and r.stdout.startswith("lmobj 0.1.0")


def test_ci_runs_the_readme_test_command_inside_a_new_venv():
    """`.ci/run` makes a virtual environment on the clean checkout and runs the README's test command,
    verbatim, inside it (not in the machine's global interpreter)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    test_cmd = re.findall(r"```sh\n(.*?)\n```", readme, re.S)[1]
    assert test_cmd == "pip install -e '.[test]' && python -m pytest"
    lines = [line.strip() for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()]
    code = [line for line in lines if line and not line.startswith("#")]
    assert code.count(test_cmd) == 1
    at = code.index(test_cmd)
    made = next(i for i, line in enumerate(code) if " -m venv " in line)
    activated = next(i for i, line in enumerate(code) if re.match(r"(\.|source) .*/bin/activate", line))
    assert made < activated < at


#: dependencies whose APIs change between releases: bounded above to the releases tested
BOUNDED = ("lark", "pin", "pybullet", "rerun-sdk")


def test_dependencies_that_break_apis_are_bounded_and_the_installed_versions_fit():
    """Each of BOUNDED has a compatible-release upper bound in pyproject.toml (the same in the extras),
    and the version installed here, the one this suite tests (listed in the test run's header), is
    within it."""
    import tomllib
    from importlib.metadata import version

    from packaging.requirements import Requirement

    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    requirements = [Requirement(r) for r in project["dependencies"]]
    requirements += [Requirement(r) for extra in project["optional-dependencies"].values() for r in extra]
    for name in BOUNDED:
        specs = {str(r.specifier) for r in requirements if r.name == name}
        assert specs, name
        for spec in map(str, specs):
            assert "<" in spec or "~=" in spec, f"{name}{spec} has no upper bound"
        assert len(specs) == 1, (name, specs)  # the extras bound it the same way
        spec = next(r.specifier for r in requirements if r.name == name)
        assert spec.contains(version(name), prereleases=True), f"{name} {version(name)} is not within {spec}"
