"""Do the tests notice when a rule breaks? A hand list of deliberate mutations, each applied to a copy of
the repository's files (those git does not ignore) in a temporary folder and run against the tests meant to catch it, in a
subprocess that imports the copy (``lmobj`` assembled from the copy's folders, ahead of the installed
package). The unmutated copy is run first: its tests must pass, or no result means anything.

    python benchmarks/mutations.py            # all, a Markdown table on standard output
    python benchmarks/mutations.py verify     # the mutations whose name contains "verify"

Exit status 0 when every mutation is killed, 1 when one survives, 2 when a mutation no longer applies
(the code it changes moved: update the list). docs/design.md quotes the table.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("grammar", "compiler", "runtime", "targets")  # pyproject.toml's package-dir


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str
    old: str  # must occur exactly once in ``file``
    new: str
    tests: tuple[str, ...]  # pytest arguments


INVARIANTS = "tests/test_invariants.py"
MUTATIONS = (
    Mutation("ir.verify is a no-op", "compiler/ir.py",
             '    """Raise :class:`IRError` if an invariant the targets rely on does not hold."""\n',
             '    """Raise :class:`IRError` if an invariant the targets rely on does not hold."""\n    return\n',
             (INVARIANTS, "-k", "verif or invariant")),
    Mutation("CORRIGER leaves the fixed side's model", "runtime/executor.py",
             "        for name in n.corrects:", "        for name in ():", (INVARIANTS, "-k", "corriger")),
    Mutation("the contact test ignores the reading's sign", "runtime/controller.py",
             "    return value * threshold > 0 and abs(value) >= abs(s)", "    return abs(value) >= abs(s)",
             (INVARIANTS, "-k", "reading")),
    Mutation("the contact test ignores eps", "runtime/controller.py",
             "    s = threshold + eps if threshold > 0 else threshold - eps", "    s = threshold",
             (INVARIANTS, "-k", "reading")),
    Mutation("a GARDE threshold with the wrong sign", "compiler/lowering/contacts.py",
             "        out.append(ir.Guard(rel.text, k, s * FORCE))",
             "        out.append(ir.Guard(rel.text, k, -s * FORCE))",
             (INVARIANTS, "-k", "reaction or approach")),
    Mutation("the approach's own guard with the wrong sign", "compiler/lowering/contacts.py",
             "own = ir.Guard(rel.text, k, FORCE if seek[k] < 0 else -FORCE, garde=False)",
             "own = ir.Guard(rel.text, k, FORCE if seek[k] > 0 else -FORCE, garde=False)",
             (INVARIANTS, "-k", "reaction or approach")),
    Mutation("a contact threshold with the wrong sign", "compiler/lowering/contacts.py",
             "threshold = FORCE if seek[k_axis] < 0 else -FORCE", "threshold = FORCE if seek[k_axis] > 0 else -FORCE",
             (INVARIANTS, "-k", "reaction or approach")),
    Mutation("setpoints taken at full precision", "runtime/controller.py",
             "    t = np.round(np.asarray(pose.t, float), SETPOINT_DECIMALS[0]) + 0.0\n"
             "    q = np.round(matrix_to_quaternion(pose.R), SETPOINT_DECIMALS[1])\n"
             "    return Pose(quaternion_to_matrix(q), t)",
             "    return pose", ("tests/test_conformance.py", "-k", "setpoints")),
    Mutation("the LM writes 6 decimals, not the IR's", "targets/lm.py",
             'DECIMALS = 10  # as the IR JSON\'s (targets/ir.py)', "DECIMALS = 6",
             ("tests/test_lower.py", "-k", "thesis_functions or radians")),
    Mutation("joint goals outside the limits accepted", "runtime/controller.py",
             "            self._within_limits(q_goal)\n", "",
             ("tests/test_lm.py", "-k", "outside_the_limits")),
    Mutation("a division by a constant zero compiles", "compiler/lowering/context.py",
             'if e.op == "/" and ir.constant(right) is not None', 'if False and ir.constant(right) is not None',
             ("tests/test_bad_input.py", "-k", "E509")),
)


def copy_tree(dest: Path) -> None:
    """The files git does not ignore (as in the working tree), and ``_import/lmobj/<folder>`` links for the import."""
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in files.decode().split("\0"):
        if name and (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    (dest / "_import" / "lmobj").mkdir(parents=True)
    for folder in PACKAGES:
        os.symlink(dest / folder, dest / "_import" / "lmobj" / folder)


def run_tests(tree: Path, tests: tuple[str, ...]) -> tuple[int, float, str]:
    env = dict(os.environ, PYTHONPATH=str(tree / "_import"), PYTHONDONTWRITEBYTECODE="1")
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider", *tests], cwd=tree,
                       env=env, capture_output=True, text=True, timeout=1800)
    return r.returncode, time.perf_counter() - t0, (r.stdout + r.stderr).strip().splitlines()[-1:][0]


def check(tree: Path) -> None:
    """The copy is what the subprocess imports (not the installed package)."""
    env = dict(os.environ, PYTHONPATH=str(tree / "_import"))
    out = subprocess.run([sys.executable, "-c", "import lmobj.compiler.ir as m; print(m.__file__)"], env=env,
                         capture_output=True, text=True, check=True).stdout.strip()
    assert out.startswith(str(tree)), out


def main(argv: list[str]) -> int:
    chosen = [m for m in MUTATIONS if not argv or any(a.lower() in m.name.lower() for a in argv)]
    status = 0
    with tempfile.TemporaryDirectory(prefix="lmobj-mutations-") as tmp:
        tree = Path(tmp) / "tree"
        copy_tree(tree)
        check(tree)
        tests = sorted({t for m in chosen for t in m.tests if t.startswith("tests/")})
        rc, seconds, tail = run_tests(tree, tuple(tests))
        if rc != 0:
            print(f"the unmutated tests fail ({tail}): no mutation result means anything", file=sys.stderr)
            return 2
        print(f"unmutated: {', '.join(tests)} pass ({seconds:.0f} s)\n")
        print("| mutation | file | tests | result |")
        print("|---|---|---|---|")
        for m in chosen:
            path = tree / m.file
            text = path.read_text(encoding="utf-8")
            if text.count(m.old) != 1:
                print(f"| {m.name} | `{m.file}` | | no longer applies ({text.count(m.old)} matches) |")
                status = max(status, 2)
                continue
            path.write_text(text.replace(m.old, m.new), encoding="utf-8")
            try:
                rc, seconds, tail = run_tests(tree, m.tests)
            finally:
                path.write_text(text, encoding="utf-8")
            killed = rc == 1  # pytest: 1 tests failed (2+ would be an error of the run itself)
            print(f"| {m.name} | `{m.file}` | `{' '.join(m.tests)}` | "
                  f"{'killed' if killed else 'SURVIVED' if rc == 0 else f'error (exit {rc})'}: {tail} |")
            if not killed:
                status = max(status, 1)
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
