"""The LM dialect read back (docs/lm.md): every compiled example parses and checks; malformed LM gets
located diagnostics, never a traceback; the writer sets the speed and the mode on every path; the
interpreter's own faults stop a run at the statement."""

from __future__ import annotations

import random
import shutil
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, example_programs, sampled
from lmobj.compiler import lm_dialect as D
from lmobj.compiler.diagnostics import Diagnostics
from lmobj.compiler.pipeline import compile_program
from lmobj.compiler.source import SourceFile
from lmobj.runtime import lm_syntax as S
from lmobj.runtime.lm_check import check_lm
from lmobj.runtime.load import load

ANNEXE = EXAMPLES / "annexe-a" / "simplifie.lmo"
WORLD = EXAMPLES / "annexe-a" / "annexe-a.lmw"


def lm_text(program: Path, **kw) -> str:
    r = compile_program(program, target="lm", **kw)
    assert r.ok, r.diagnostics
    return r.output


def read(text: str, name: str = "p.lm", world=None):
    diags = Diagnostics()
    program = S.parse_lm(SourceFile.from_text(name, text), diags)
    symbols = check_lm(program, diags, world) if program is not None else None
    return program, symbols, diags.sorted()


def codes(diags) -> list[tuple[str, int, int]]:
    return [(d.code, *d.span.file.line_col(d.span.start)) for d in diags]


@pytest.mark.parametrize("program", example_programs(), ids=lambda p: p.stem)
def test_every_compiled_example_reads_back_and_checks(program, tmp_path):
    out = tmp_path / f"{program.stem}.lm"
    out.write_text(lm_text(program, out_dir=tmp_path, emit_src=True), encoding="utf-8")
    loaded = load(out)
    assert loaded.ok, [(d.code, d.message) for d in loaded.diagnostics]
    assert loaded.world is not None and loaded.world.source.name.endswith(".lmw")
    # --emit-src's comments map statements back to the LM-OBJ lines
    lines = {s.source_line for s in S.walk(loaded.lm.body)} - {None}
    assert len(lines) >= 2


def _program(body: str, decls: str = "") -> str:
    return f"PROGRAMME p ;\nMONDE 'annexe-a.lmw' ;\n{'VAR ' + decls if decls else ''}\nDEBUT\n{body}\nFIN .\n"


@pytest.mark.parametrize("text,expected", [
    (_program("  VITESSE(0.5)\n  MODE LIBRE ;"), [("L001", 6, 3)]),
    (_program("  { approche\n  VITESSE(0.5) ;"), [("L002", 5, 3)]),
    (_program("  DEPLACER ROBOT A cible ;"), [("L101", 5, 20)]),
    (_program("  i := 1 ;", "i : ENTIER ; i : REEL ;"), [("L102", 3, 18)]),
    (_program("  ROBOT := STATION ;"), [("L103", 5, 3)]),
    (_program("  FX := 1.0 ;"), [("L103", 5, 3)]),
    (_program("  n := FZ / 2 ;", "n : ENTIER ;"), [("L201", 5, 8)]),
    (_program("  DEPLACER ROBOT DE VECT(0.0, 0.0, 1.0) ;"), [("L201", 5, 21)]),
    (_program("  f := ROBOT * STATION ;", "f : REPERE ;"), [("L201", 5, 8)]),
    (_program("  SI 1 ALORS OUVRIR FINSI ;"), [("L201", 5, 6)]),
    (_program("  iret := fcorff(ROBOT, 2, VZ, -15.0, 4.0, 3.0) ;", "iret : ENTIER ;"), [("L202", 5, 11)]),
    (_program("  iret := fcorf(ROBOT, 2, VZ, -15.0, 4.0) ;", "iret : ENTIER ;"), [("L203", 5, 11)]),
    (_program("  LIER b A ROBOT PAR IDENTITE ;", "b : OBJET 'bloc' ;"), [("L201", 5, 22)]),
    (_program("  t[1] := VECT(1.0, 0.0, 0.0) ;", "t : TABLEAU [1..2] DE ENTIER ;"), [("L201", 5, 11)]),
    ("PROGRAMME p ;\nDEBUT\n  OUVRIR ;\n", [("L001", 4, 1)]),
    ("PROGRAMME p ;\nDEBUT\n  x := 'non fini ;\nFIN .\n", [("L001", 3, 8)]),
])
def test_malformed_lm_is_located(text, expected):
    _, _, diags = read(text)
    assert codes(diags) == expected, [(d.code, d.message) for d in diags]


def test_unknown_names_and_objects_get_suggestions():
    from lmobj.compiler.pipeline import check_world

    world = check_world(WORLD).world
    _, _, diags = read(_program("  iret := fcorff(ROBOT, 2, VZ, -15.0, 4.0, 3.0) ;\n  DEPLACER ROBOT A ciblee ;",
                                "iret : ENTIER ; cible : REPERE ; b : OBJET 'blok' ;"), world=world)
    assert [(d.code, d.help) for d in diags] == [
        ("L302", "did you mean `bloc`?"), ("L202", "did you mean `fcorf` or `fcorfv` or `fcorr`?"), ("L101", "did you mean `cible`?")]


def test_a_program_without_world_is_an_error(tmp_path):
    path = tmp_path / "p.lm"
    path.write_text("PROGRAMME p ;\nDEBUT\n  OUVRIR ;\nFIN .\n", encoding="utf-8")
    loaded = load(path)
    assert [d.code for d in loaded.diagnostics] == ["L301"] and not loaded.ok
    assert load(path, WORLD).ok  # --world gives the cell


def test_names_and_keywords_are_case_insensitive_and_strings_keep_their_case():
    program, _, diags = read("programme P ;\nMonde 'Annexe-A.lmw' ;\nvar I : entier ;\ndebut\n  i := 1 ;\n"
                             "  si I = 1 alors echec(3, 'Arête A1') finsi ;\nfin .\n")
    assert diags == []
    assert program.world == "Annexe-A.lmw"
    fail = program.body[1].then[0]
    assert isinstance(fail, S.Fail) and fail.message == "Arête A1"


# -- mutations: parse and check never raise ------------------------------------------------------------

def _mutants(text: str, rng: random.Random, n: int):
    tokens = text.split(" ")
    for _ in range(n):
        t = list(tokens)
        k = rng.randrange(4)
        i = rng.randrange(len(t))
        if k == 0:
            del t[i]
        elif k == 1:
            t.insert(i, rng.choice(["(", ")", ";", ":=", "FINSI", "DEBUT", "-", "*", "'", "{", "VECT(", "1e400",
                                    "ROBOT", "SI", "x", "1..2", "TABLEAU", "."]))
        elif k == 2:
            j = rng.randrange(len(t))
            t[i], t[j] = t[j], t[i]
        else:
            yield " ".join(t)[: rng.randrange(len(text))]
            continue
        yield " ".join(t)


@pytest.mark.parametrize("program", [EXAMPLES / "goujon" / "goujon.lmo", ANNEXE,
                                     EXAMPLES / "bas-niveau" / "bas-niveau.lmo"], ids=lambda p: p.stem)
def test_mutated_lm_gives_diagnostics_not_tracebacks(program):
    text = lm_text(program)
    rng = random.Random(program.stem)
    seen = 0
    for mutant in _mutants(text, rng, 150):
        _, _, diags = read(mutant)
        for d in diags:
            assert d.code.startswith("L") or d.code == "E017", (d.code, d.message)
            assert d.span is not None
        seen += bool(diags)
    assert seen > 100  # most mutants are wrong, and say so


# -- the writer: speed and mode on every path ------------------------------------------------------

def _states_at_moves(program: S.Program) -> dict[int, set]:
    """For every statement that moves the robot (DEPLACER, a motion function), the (VITESSE, MODE)
    pairs it can run with, over every path (branches both ways, loops to their fixpoint)."""
    out: dict[int, set] = {}

    def calls(e):
        if isinstance(e, S.Call):
            yield e
            for a in e.args:
                yield from calls(a)
        elif isinstance(e, (S.Bin,)):
            yield from calls(e.left)
            yield from calls(e.right)
        elif isinstance(e, (S.Not, S.Neg)):
            yield from calls(e.operand)

    def block(stmts, states: set) -> set:
        for s in stmts:
            states = stmt(s, states)
        return states

    def stmt(s, states: set) -> set:
        if isinstance(s, S.Speed):
            return {(float(s.value.value), m) for _, m in states}
        if isinstance(s, S.Mode):
            return {(v, s.mode) for v, _ in states}
        if isinstance(s, (S.MoveTo, S.MoveBy)):
            out.setdefault(s.line, set()).update(states)
        if isinstance(s, (S.Assign, S.CallStmt)):
            for c in calls(s.value if isinstance(s, S.Assign) else s.call):
                if c.name.key in D.MOTION_FUNCTIONS:
                    out.setdefault(c.line, set()).update(states)
        if isinstance(s, S.If):
            return block(s.then, set(states)) | block(s.else_, set(states))
        if isinstance(s, S.While):
            head = set(states)
            while True:
                after = block(s.body, set(head))
                if after <= head:
                    return head
                head |= after
        return states
    block(program.body, {(1.0, "LIBRE")})
    return out


LOOPS = """(INIT-GEO "annexe-a.lmw")
(REALISER-S (r-robot SUR r0) (VIA (c0 c1 c2 c3)))
(SAISIR (r-robot SUR r-prise0))
(REALISER-S (r-robot SUR r1))
(REALISER-C (face-F1 SUR face-B1))
(CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 -1)) (AMPLITUDE 0.5))
(I = 0)
(TANTQUE (I < 2) FAIRE
  (CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 -1)) (AMPLITUDE 0.5))
  (REALISER-S (r-robot (TRANSLAT (0 0 -1) 5)))
  (I = I + 1))
(COND ((Fz > 1) (CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 -1)) (AMPLITUDE 0.5)))
      (SINON (REALISER-S (r-robot (TRANSLAT (0 0 -1) 5)))))
(COND ((Fz > 1) (REALISER-S (r-robot (TRANSLAT (0 0 -1) 5))))
      (SINON (CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 -1)) (AMPLITUDE 0.5))))
(REALISER-S (r-robot (TRANSLAT (0 0 -1) 5)))
(CORRIGER (face-F1 SUR face-B1) (SUIVANT (Fx Fy 0)) (AMPLITUDE 0.5))
(CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 -1)) (AMPLITUDE 0.5))
(LACHER (r-robot SUR r3))
"""


@pytest.mark.parametrize("program", example_programs() + ["loops"], ids=lambda p: getattr(p, "stem", p))
def test_every_move_runs_at_its_own_speed_on_every_path(program, tmp_path):
    """A correction in the second iteration of a loop, or in a SINON branch after a transfer, must not
    run at the transfer's speed (the old writer remembered the last VITESSE it printed, whatever the
    path), nor a correction after one whose direction, read at run time, may be zero (it moves nothing
    and sets no speed): every move is reached with one speed and one mode only."""
    if program == "loops":
        program = tmp_path / "loops.lmo"
        program.write_text(LOOPS, encoding="utf-8")
        world = WORLD
    else:
        world = None
    text = lm_text(program, world=world)
    parsed, _, diags = read(text)
    assert diags == []
    states = _states_at_moves(parsed)
    assert states and all(len(s) == 1 for s in states.values()), {k: v for k, v in states.items() if len(v) > 1}
    if program.name == "loops.lmo":  # and the corrections are fine moves: 0.05 in CARTESIEN
        lines = text.splitlines()
        corrections = [n for n, line in enumerate(lines, start=1) if "DEPLACER ROBOT DE TRANSLAT(VECT(0.000000, "
                       "0.000000, -1.000000), 0.500000)" in line]
        assert len(corrections) == 5 and all(states[n] == {(0.05, "CARTESIEN")} for n in corrections)


# -- the sign rule ---------------------------------------------------------------------------------

def test_one_sign_rule_for_every_directed_contact():
    """docs/lm.md: the motion is along the axis when the threshold is negative, against it when
    positive; the writer's axis for a direction is its inverse."""
    assert np.allclose(D.seek_direction([0, 0, 1], -15), [0, 0, 1])  # fcorf(…, VZ, -15, …): along +z
    assert np.allclose(D.seek_direction([1, 0, 0], 15), [-1, 0, 0])
    rng = np.random.default_rng(0)
    for _ in range(20):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        for seuil in (-15.0, 15.0):
            assert np.allclose(D.seek_direction(D.axis_of(d, seuil), seuil), d)


def test_planner_program_seeks_where_the_ir_does():
    """Annexe A's planner program: each contact call of the LM, read with the sign rule, moves along the
    IR's direction (step 5 toward the wall B2, not away from it as the old fcorfv said)."""
    import json

    ir = json.loads(compile_program(EXAMPLES / "annexe-a" / "planifie.lmo", target="ir").output)
    directions = [c["direction"] for c in _walk_json(ir["instructions"]) if c["node"] == "Contact"
                  and c["rotation"] is None]
    program, _, _ = read(lm_text(EXAMPLES / "annexe-a" / "planifie.lmo"))
    seeks = []
    for s in S.walk(program.body):
        if isinstance(s, S.Assign) and isinstance(s.value, S.Call) and s.value.name.key in ("fcorf", "ctcptpl",
                                                                                             "ctctdrpl"):
            args = s.value.args
            if s.value.name.key == "fcorf":
                axis, seuil = {"vx": [1, 0, 0], "vy": [0, 1, 0], "vz": [0, 0, 1]}[args[2].key], _num(args[3])
            elif s.value.name.key == "ctcptpl":
                axis, seuil = np.eye(3)[int(args[0].value)], _num(args[1])
            else:
                axis, seuil = np.eye(3)["xyz".index(D.IRS[int(args[3].value)][0])], _num(args[1])
            seeks.append(D.seek_direction(axis, seuil))
    assert np.allclose(seeks, directions)
    assert np.allclose(directions[1], [-1, 0, 0])  # step 5: towards the wall, along the tool's -x


def _num(e) -> float:
    return -e.operand.value if isinstance(e, S.Neg) else e.value


def _walk_json(nodes):
    for n in nodes:
        yield n
        for b in n.get("body", []):
            yield from _walk_json([b])
        for c in n.get("clauses", []):
            yield from _walk_json(c["body"])


# -- the interpreter's own faults ------------------------------------------------------------------

FAULTS = {
    "index": ("  t[3] := 1 ;", "t : TABLEAU [1..2] DE ENTIER ;", "t[3] is outside its bounds [1..2]", 5),
    "division": ("  x := 1.0 / (FX - FX) ;", "x : REEL ;", "division by zero", 5),
    "unbound": ("  f := STATION ;\n  DEPLACER f DE IDENTITE ;", "f : REPERE ;", "f is not bound to ROBOT", 6),
    "fixed": ("  LIER c A ROBOT ;", "c : OBJET 'coin' ;", "coin is a fixed solid", 5),
    "speed": ("  VITESSE(2.0) ;", "", "VITESSE(2) is outside [0.001, 1]", 5),
    "zero": ("  iret := fcorf(ROBOT, 2, VZ, 0.0, 4.0, 3.0) ;", "iret : ENTIER ;", "a contact threshold of 0", 5),
    "echec": ("  SI iret = 0 ALORS ECHEC(12, 'contact (face-F1 SUR face-B1)') FINSI ;", "iret : ENTIER ;",
              "ECHEC(12): contact (face-F1 SUR face-B1)", 5),
    "plans-zero": ("  plans(VECT(0, 0, 0), 0, tn, 0, tb) ;", "tn : TABLEAU [1..1] DE VECTEUR ;\n"
                   "  tb : TABLEAU [1..1] DE VECTEUR ;", "plans: the contact's normal is a zero vector", 6),
    "plans-count": ("  tn[1] := VZ ;\n  plans(VX, 1, tn, 0, tb) ;\n  iret := fcorf(ROBOT, 2, VZ, -15.0, 4.0, 3.0) ;",
                    "tn : TABLEAU [1..1] DE VECTEUR ;\n  tb : TABLEAU [1..1] DE VECTEUR ;\n  iret : ENTIER ;",
                    "plans gives the planes of 1 kept contacts, fcorf keeps 0", 9),
}


@pytest.mark.parametrize("case", sorted(FAULTS))
def test_run_time_faults_stop_at_the_statement(case, tmp_path):
    from lmobj.runtime.executor import Options
    from lmobj.runtime.run import execute_loaded

    body, decls, message, line = FAULTS[case]
    if case == "echec":
        body = "  iret := 0 ;\n" + body
        line = 6
    path = tmp_path / "p.lm"
    path.write_text(_program(body, decls).replace("annexe-a.lmw", str(WORLD)), encoding="utf-8")
    loaded = load(path)
    assert loaded.ok, [(d.code, d.message) for d in loaded.diagnostics]
    report = execute_loaded(loaded, Options(), model_dir=tmp_path)
    assert report.status == "failed" and report.input == "lm"
    assert message in report.failure["message"] and report.failure["line"] == line, report.failure
    assert report.failure["file"] == str(path)
    if case == "echec":
        assert report.failure["source_line"] == 12 and report.failure["instr"] == "ECHEC"


def test_running_lm_imports_no_recorder(tmp_path):
    out = tmp_path / "s.lm"
    out.write_text(lm_text(ANNEXE, out_dir=tmp_path), encoding="utf-8")
    code = ("import sys; from lmobj.compiler.cli import lmobj_main; "
            f"code = lmobj_main(['run', {str(out)!r}]); print(code, 'rerun' in sys.modules, 'toppra' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.stdout.strip().splitlines()[-1] == "0 False True", r.stdout + r.stderr


# -- lmobj run prog.lm / prog.json -----------------------------------------------------------------

def _lmobj(*args, cwd: Path | None = None):
    return subprocess.run([sys.executable, "-m", "lmobj.runtime", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


def test_the_compiled_files_run_from_the_command_line(tmp_path):
    """`lmobjc X.lmo -o X.lm && lmobj run X.lm`, from another folder; the same for the IR file; the
    report says which input ran."""
    lm, ir = tmp_path / "out" / "simplifie.lm", tmp_path / "out" / "simplifie.json"
    lm.parent.mkdir()
    for out, target in ((lm, "lm"), (ir, "ir")):
        r = subprocess.run([sys.executable, "-m", "lmobj.compiler.cli", str(ANNEXE), "--target", target, "-o", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    import json

    for path in (lm, ir):
        report = tmp_path / f"{path.suffix[1:]}.json"
        r = _lmobj("run", str(path), "--report", str(report), cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert f"ok: {path} ran to its end" in r.stdout and re.search(r"^  bloc +\d", r.stdout, re.M), r.stdout
        assert json.loads(report.read_text())["input"] == {".lm": "lm", ".json": "ir"}[path.suffix]


def test_a_failed_lm_run_names_the_lm_line_and_the_source_line(tmp_path):
    out = tmp_path / "s.lm"
    r = subprocess.run([sys.executable, "-m", "lmobj.compiler.cli", str(ANNEXE), "--emit-src", "-o", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    p = _lmobj("run", str(out), "--displace", "coin=0,0,-20")
    assert p.returncode == 3, p.stderr
    line = next(n for n, text in enumerate(out.read_text().splitlines(), start=1) if "ECHEC(11," in text)
    assert (f"{out}:{line}:" in p.stderr and "error: ECHEC(11): contact (face-F1 SUR face-B1): no contact within "
            "dis-max 6.0 mm along +z" in p.stderr and "(source line 11)" in p.stderr), p.stderr


@pytest.mark.parametrize("content,message", [
    ("PROGRAMME p ;\nDEBUT\n  OUVRIR\n  FERMER ;\nFIN .\n", "error[L001]"),
    ("{ not closed\n", "error[L002]"),
    ("", "error[L001]"),
])
def test_malformed_lm_files_are_diagnostics_exit_1(content, message, tmp_path):
    path = tmp_path / "bad.lm"
    path.write_text(content, encoding="utf-8")
    p = _lmobj("run", str(path), "--world", str(WORLD))
    assert p.returncode == 1 and message in p.stderr and "Traceback" not in p.stderr, p.stderr


@pytest.mark.parametrize("content,message", [
    ("not json", "not JSON"),
    ('{"format": "lmobj-ir/2"}', "not an lmobj-ir/1 document"),
    ('{"format": "lmobj-ir/1"}', "malformed document"),
    ('[1, 2]', "not an lmobj-ir/1 document"),
])
def test_malformed_ir_files_are_errors_exit_1(content, message, tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(content, encoding="utf-8")
    p = _lmobj("run", str(path), "--world", str(WORLD))
    assert p.returncode == 1 and message in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_a_tampered_ir_file_is_refused(tmp_path):
    """The IR's own invariants are checked when it is read: a speed of 7 is not run."""
    import json

    doc = json.loads(compile_program(ANNEXE, target="ir").output)
    doc["instructions"][0]["speed"] = 7.0
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    p = _lmobj("run", str(path), "--world", str(WORLD))
    assert p.returncode == 1 and "speed 7.0 outside [0.001, 1]" in p.stderr, p.stderr
    doc["instructions"][0]["speed"] = float("nan")
    path.write_text(json.dumps(doc), encoding="utf-8")
    p = _lmobj("run", str(path), "--world", str(WORLD))
    assert p.returncode == 1 and "NaN is not a number a program can hold" in p.stderr, p.stderr


def test_ir_round_trips_through_its_json():
    """Reading the IR back gives the same document (every node, expression and pose)."""
    import json

    from lmobj.targets.ir import load as load_ir, to_json

    for program in example_programs():
        text = compile_program(program, target="ir").output
        again = json.dumps(to_json(load_ir(text, str(program.with_suffix(".json")))), indent=1)
        assert _close(json.loads(again), json.loads(text)), program


def _close(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return abs(a - b) <= 1e-9
    return a == b


@pytest.mark.parametrize("target", ["lm", "ir"])
def test_joint_goals_outside_the_limits_stop_the_run(target, tmp_path):
    """An LM or IR file may hold any joint coordinates (the compiler checks its own, E402): -1e9° on an
    axis made a 109 GiB trajectory (MemoryError, exit 4), 100000° a run that never ended."""
    import json

    from lmobj.compiler.cli import lmobj_main

    program = EXAMPLES / "bas-niveau" / "bas-niveau.lmo"
    shutil.copytree(program.parent, tmp_path / "b")
    program = tmp_path / "b" / program.name
    r = compile_program(program, target=target, emit_src=True)
    if target == "lm":
        text = r.output.replace("DEPLACER-AXES A 0.000000, 20.000000, 95.000000,",
                                "DEPLACER-AXES A 0.000000, 20.000000, 1e9,", 1)
    else:
        doc = json.loads(r.output)
        moves = [n for n in doc["instructions"] if n.get("node") == "MoveJoints" and n["joints_deg"][2] == 95.0]
        moves[0]["joints_deg"][2] = 1e9
        text = json.dumps(doc)
    assert text != r.output
    path = tmp_path / "b" / ("p.lm" if target == "lm" else "p.json")
    path.write_text(text, encoding="utf-8")
    report = tmp_path / "r.json"
    assert lmobj_main(["run", str(path), "--report", str(report)]) == 3
    failure = json.loads(report.read_text(encoding="utf-8"))["failure"]
    assert "axis 3 to 1e+09° is outside its limits [-150°, 150°]" in failure["message"]
    assert failure.get("source_line", failure["line"]) == 7


EDGE_NUMBERS = ["0", "-0", "1e9", "-1e9", "1e-300", "360", "-1", "2", "0.5", "1000", "100000", "-5", "1e-9"]
LM_NUMBER = re.compile(r"(?<![A-Za-z_\d.])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
RUN_MUTANTS = [(p.stem, seed) for p in (ANNEXE, EXAMPLES / "goujon" / "goujon.lmo", EXAMPLES / "cube" / "cube.lmo",
                                         EXAMPLES / "bas-niveau" / "bas-niveau.lmo") for seed in range(10)]


@pytest.mark.parametrize("stem, seed", sampled(RUN_MUTANTS, lambda v: v[1] == 0), ids=lambda v: str(v))
def test_lm_files_with_numbers_changed_run_to_an_outcome(stem, seed, tmp_path):
    """An LM file is a user's to edit: one to three numbers of the statements changed to edge values
    (0, ±1e9, 1e-300, 100000, …) and run. It ends as a run does — to its end (0), a diagnostic (1), a
    failure at a line (3) — never an internal error (4) or a run without end (joint goals of ±1e9°
    did both)."""
    from lmobj.compiler.cli import lmobj_main

    program = next(p for p in example_programs() if p.stem == stem)
    shutil.copytree(program.parent, tmp_path / "x")
    text = compile_program(tmp_path / "x" / program.name, target="lm", emit_src=True).output
    rng = random.Random(f"{stem}-{seed}")
    spots = [m for m in LM_NUMBER.finditer(text) if m.start() > text.index("DEBUT")]
    for m in sorted(rng.sample(spots, rng.randint(1, 3)), key=lambda m: -m.start()):
        text = text[:m.start()] + rng.choice(EDGE_NUMBERS) + text[m.end():]
    path = tmp_path / "x" / "mutant.lm"
    path.write_text(text, encoding="utf-8")
    assert lmobj_main(["run", str(path), "--report", str(tmp_path / "r.json")]) in (0, 1, 3)
