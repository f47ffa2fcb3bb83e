"""A seeded, in-process fuzzer of the whole compiler (parse, world, check, lower, static checks, LM).

Inputs come from three generators, drawn in turn from one ``random.Random(seed)``:

- ``generate``: grammar-aware programs over an example world's own names — motions, contacts, CORRIGER,
  VIA, GARDE, MAINTENIR, TANTQUE and COND nests, assignments, model files — with numbers and vectors
  drawn from edge values (zero, subnormal, huge, out of range, negative) as well as ordinary ones;
- ``mutate``: token mutations of every example program and world (delete, insert, swap, duplicate,
  parentheses) and numeric mutations (a number replaced by an edge value);
- worlds: an example world with numbers replaced by edge values, compiled with its example program.

Each input runs under a limit of CPU time (``ITIMER_PROF``: the machine's load does not count). :func:`campaign` returns the count and the *classes* of
failures: an internal error (E999, by where it was raised), a diagnostic without a span, an input over
the time limit. tests/test_fuzz_campaign.py runs a sample in the default suite and a long campaign under
``-m slow``.
"""

from __future__ import annotations

import random
import re
import signal
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from lmobj.compiler.pipeline import Result, check_world, compile_program
from lmobj.compiler.source import SourceFile

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"|;[^\n]*|[()]|[^\s()";]+')
NUMBER = re.compile(r"(?<![\w.-])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w.])")

EDGE_NUMBERS = ["0", "-0", "1e-320", "1e-13", "1e-7", "0.5", "1", "-1", "2", "10", "90", "180", "360",
                "1000", "1e6", "1e9", "-1e9", "1e10", "1e300", "1e400", "-5", "3.5", "100"]
SENSORS = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]


class _Timeout(BaseException):  # not an Exception: the pipeline must not turn it into an E999
    pass


def _alarm(signum, frame):
    raise _Timeout()


@dataclass
class Findings:
    count: int = 0
    classes: Counter = field(default_factory=Counter)
    examples: dict = field(default_factory=dict)  # class -> the first input that showed it
    slowest: float = 0.0

    def add(self, cls: str, text: str) -> None:
        self.classes[cls] += 1
        self.examples.setdefault(cls, text)


def classify(result: Result) -> list[str]:
    """The failure classes of one result (empty: well behaved)."""
    out = []
    for d in result.diagnostics:
        if d.code == "E999":
            where = d.notes[0] if d.notes else ""
            out.append(f"E999 {d.message.split(':', 1)[-1].split(':')[0].strip()} {where}")
        elif d.span is None:
            out.append(f"no span {d.code}")
    if result.internal_error and not out:
        out.append("internal error")
    return out


# -- generation -------------------------------------------------------------------------------------

@dataclass
class _Names:
    frames: list
    faces: list
    edges: list
    points: list
    vectors: list
    configs: list
    world: str


def _names(world: Path) -> _Names:
    result = check_world(world)
    w = result.world
    kinds: dict = {}
    for e in w.entities:
        kinds.setdefault(e.kind.value, []).append(e.qualified)
    return _Names(kinds.get("REPERE", []), kinds.get("FACE", []) + kinds.get("PLAN", []),
                  kinds.get("ARETE", []) + kinds.get("AXE", []) + kinds.get("DROITE", []),
                  kinds.get("SOMMET", []) + kinds.get("POINT", []), kinds.get("VECTEUR", []),
                  kinds.get("CONFIG", []), world.name)


class Generator:
    def __init__(self, rng: random.Random, names: _Names):
        self.rng, self.n = rng, names

    def num(self) -> str:
        r = self.rng.random()
        if r < 0.3:
            return self.rng.choice(EDGE_NUMBERS)
        if r < 0.4:
            return f"({self.num()} {self.rng.choice('+-*/')} {self.num()})"
        if r < 0.45:
            return "I"
        return f"{self.rng.uniform(-200, 200):.3g}"

    def vec(self) -> str:
        r = self.rng.random()
        if r < 0.15 and self.n.vectors:
            return self.rng.choice(self.n.vectors)
        if r < 0.25:
            return "(0 0 0)"
        if r < 0.32:
            return f"({self.rng.choice(SENSORS)} {self.rng.choice(SENSORS)} 0)"
        return f"({self.num()} {self.num()} {self.num()})"

    def pick(self, *lists) -> str:
        pool = [x for lst in lists for x in lst]
        return self.rng.choice(pool) if pool else "r-robot"

    def transform(self, depth: int = 0) -> str:
        r = self.rng.random()
        if r < 0.4:
            return f"(TRANSLAT {self.vec()} {self.num()})"
        if r < 0.7:
            return f"(ROT {self.vec()} {self.num()})"
        if r < 0.9 or depth > 1:
            return f"(TRSF {self.vec()} ({self.num()} {self.num()} {self.num()} {self.num()}))"
        return f"(COMPOSE {self.transform(depth + 1)} {self.transform(depth + 1)})"

    def relation(self, contact: bool = False) -> str:
        if contact or self.rng.random() < 0.5:
            a = self.pick(self.n.faces, self.n.edges, self.n.points)
            b = self.pick(self.n.faces, self.n.edges, self.n.points)
        else:
            a, b = "r-robot", self.pick(self.n.frames)
        return f"({a} SUR {b})"

    def situation(self, contact: bool = False) -> str:
        r = self.rng.random()
        if not contact and r < 0.25:
            return f"(r-robot {self.transform()})"
        if not contact and r < 0.32 and self.n.configs:
            return self.rng.choice(self.n.configs)
        if r < 0.8:
            return self.relation(contact)
        return f"({self.relation(contact)} {self.relation(contact)})"

    def direction(self) -> str:
        r = self.rng.random()
        if r < 0.5:
            return self.vec()
        if r < 0.7:
            return f"(ROTATION :AXE {self.pick(self.n.edges)})"
        if r < 0.85:
            return f"(ROTATION :AXE (MAKE-AXE :PT {self.vec()} :VECT {self.vec()}))"
        return f"({self.vec()} {self.vec()})"

    def condition(self) -> str:
        r = self.rng.random()
        if r < 0.5:
            return f"({self.rng.choice(SENSORS)} {self.rng.choice(['>', '<', '>=', '<='])} {self.num()})"
        if r < 0.8:
            return f"(NON (VRF-SITUATION {self.relation(True)}))"
        return "T"

    def instruction(self, depth: int) -> str:
        r = self.rng.random()
        clauses = ""
        if self.rng.random() < 0.2:
            clauses += f" (VIA {self.situation()})"
        if self.rng.random() < 0.15:
            clauses += f" (GARDE {self.relation(True)})"
        if r < 0.2:
            return f"(REALISER-S {self.situation()}{clauses})"
        if r < 0.32:
            extra = f" (SUIVANT {self.direction()})" if self.rng.random() < 0.4 else ""
            if self.rng.random() < 0.3:
                extra += f" (MAINTENIR {self.relation(True)})"
            return f"(REALISER-C {self.situation(True)}{extra})"
        if r < 0.4:
            return f"(CORRIGER {self.relation(True)} (SUIVANT {self.direction()}) (AMPLITUDE {self.num()}))"
        if r < 0.48:
            return f"(SAISIR (r-robot SUR {self.pick(self.n.frames)}))"
        if r < 0.54:
            return f"(LACHER (r-robot SUR {self.pick(self.n.frames)}))"
        if r < 0.6:
            return f"(I = {self.num()})"
        if r < 0.64:
            name = self.rng.choice(['"m.lmm"', '"../x.lmm"', '"/tmp/x.lmm"', '"sub/m.lmm"', ""])
            return f"({self.rng.choice(['SAUVEGARDE-BASE', 'RESTAURATION-BASE'])}{' ' + name if name else ''})"
        if r < 0.68:
            return "(SUPPRIMER-C)" if self.rng.random() < 0.5 else f"(VRF-SITUATION {self.relation(True)})"
        if r < 0.84 and depth < 6:
            body = " ".join(self.instruction(depth + 1) for _ in range(self.rng.randint(1, 3)))
            return f"(TANTQUE {self.condition()} FAIRE {body})"
        if depth < 6:
            body = " ".join(self.instruction(depth + 1) for _ in range(self.rng.randint(1, 2)))
            sinon = f" (SINON {self.instruction(depth + 1)})" if self.rng.random() < 0.4 else ""
            return f"(COND ({self.condition()} {body}){sinon})"
        return f"(REALISER-S {self.situation()})"

    def program(self) -> str:
        lines = [f'(INIT-GEO "{self.n.world}")']
        if self.rng.random() < 0.7:
            lines.append(f"(SAISIR (r-robot SUR {self.pick(self.n.frames)}))")
        lines += [self.instruction(0) for _ in range(self.rng.randint(1, 6))]
        return "\n".join(lines) + "\n"


def mutate_tokens(rng: random.Random, text: str) -> str:
    tokens = TOKEN.findall(text)
    vocabulary = tokens + ["(", ")", "0", "(0 0 0)", "1e300", "SUR", "TANTQUE", "T", "FAIRE"]
    for _ in range(rng.randint(1, 4)):
        if not tokens:
            break
        i, j = rng.randrange(len(tokens)), rng.randrange(len(tokens))
        op = rng.choice(["delete", "insert", "swap", "duplicate", "paren"])
        if op == "delete":
            del tokens[i]
        elif op == "insert":
            tokens.insert(i, rng.choice(vocabulary))
        elif op == "swap":
            tokens[i], tokens[j] = tokens[j], tokens[i]
        elif op == "duplicate":
            tokens.insert(i, tokens[j])
        else:
            tokens.insert(i, rng.choice("()"))
    return " ".join(tokens)


def mutate_numbers(rng: random.Random, text: str) -> str:
    spots = list(NUMBER.finditer(text))
    for m in sorted(rng.sample(spots, min(len(spots), rng.randint(1, 3))), key=lambda m: -m.start()):
        text = text[:m.start()] + rng.choice(EDGE_NUMBERS) + text[m.end():]
    return text


# -- running ----------------------------------------------------------------------------------------

def _examples() -> list[tuple[Path, Path]]:
    """(program, its world) of every example."""
    out = []
    for program in sorted(EXAMPLES.glob("*/*.lmo")):
        worlds = sorted(program.parent.glob("*.lmw"))
        out.append((program, worlds[0]))
    return out


def run_one(kind: str, text: str, program: Path, world: Path, world_text: str | None) -> Result:
    """Compile ``text`` (a program, or a world when ``kind`` is "world") in memory, beside ``world``."""
    if kind == "world":
        return check_world(world, source=SourceFile.from_text(str(world), text))
    if world_text is not None:  # a mutated world, compiled with the example's program
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            w = Path(d) / world.name
            w.write_text(world_text, encoding="utf-8")
            p = Path(d) / program.name
            return compile_program(p, target="lm", source=SourceFile.from_text(str(p), text))
    return compile_program(program, target="lm", source=SourceFile.from_text(str(program), text))


def campaign(n: int, seed: int = 0, limit_s: float = 5.0, findings: Findings | None = None) -> Findings:
    """Run ``n`` inputs from ``seed``; each over ``limit_s`` seconds of CPU time is a finding."""
    rng = random.Random(seed)
    found = findings or Findings()
    examples = _examples()
    generators = {world: Generator(rng, _names(world)) for _, world in examples}
    texts = {p: p.read_text(encoding="utf-8") for pair in examples for p in pair}
    old = signal.signal(signal.SIGPROF, _alarm)
    try:
        for _ in range(n):
            program, world = rng.choice(examples)
            r = rng.random()
            world_text = None
            if r < 0.4:
                kind, text = "program", generators[world].program()
            elif r < 0.6:
                kind, text = "program", mutate_tokens(rng, texts[program])
            elif r < 0.7:
                kind, text = "program", mutate_numbers(rng, texts[program])
            elif r < 0.8:
                kind, text = "world", rng.choice([mutate_tokens, mutate_numbers])(rng, texts[world])
            else:
                kind, text, world_text = "program", texts[program], mutate_numbers(rng, texts[world])
            start = time.process_time()
            signal.setitimer(signal.ITIMER_PROF, limit_s)
            try:
                result = run_one(kind, text, program, world, world_text)
                classes = classify(result)
            except _Timeout:
                classes = [f"over {limit_s:g} s"]
            except Exception as e:  # noqa: BLE001 - an escaped exception is a finding
                classes = [f"escaped {type(e).__name__}"]
            finally:
                signal.setitimer(signal.ITIMER_PROF, 0)
            found.slowest = max(found.slowest, time.process_time() - start)
            found.count += 1
            for cls in classes:
                found.add(cls, (world_text or "") + "\n;;;\n" + text if world_text else text)
    finally:
        signal.signal(signal.SIGPROF, old)
    return found
