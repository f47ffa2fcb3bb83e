"""Front-end benchmark: parse + check throughput, and whole-process `lmobjc --check` time.

    python benchmarks/frontend.py [--instructions 10000] [--repeat 5] [--runs 15]
    python benchmarks/frontend.py --sizes 1000,10000,30000 [--repeat 5]

1. Throughput, in process (after import and a warm-up): a generated program of about 10,000
   instructions is parsed and checked against examples/annexe-a/annexe-a.lmw; median of --repeat runs.
   Two mixes: `annexe-a` repeats the body of the planned Annexe A program (long contact instructions,
   about 21 tokens each); `all-forms` cycles through every instruction form of the language.
2. Whole process: `lmobjc --check --stop-after check -q examples/annexe-a/simplifie.lmo` (the front end
   alone; `--check` also lowers and runs the static checks: benchmarks/static_checks.py) against `python -c pass`, run
   alternately --runs times each in this one run; medians, and the same with the URDF cache off
   (LMOBJ_NO_CACHE=1, so yourdfpy is imported).

3. With --sizes: only the parse time per instruction by program size (the annexe-a mix), as lmobjc parses
   (the garbage collector paused), with the collector running, raw Lark on the same text, the check's
   time per instruction, and parse + check over raw Lark.

Prints a Markdown table for docs/performance.md.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import time
from pathlib import Path

from timing import median_wall_times, print_times  # benchmarks/timing.py

ROOT = Path(__file__).resolve().parent.parent
WORLD = ROOT / "examples" / "annexe-a" / "annexe-a.lmw"

ALL_FORMS = """\
(SITUATION s{i} (face-F1 SUR face-B1))
(REALISER-S (r-robot SUR r0) (VIA (c0 c1)))
(SAISIR (r-robot SUR r-prise0))
(REALISER-S (r-robot SUR r1))
(REALISER-C (point-P1 SUR face-B1) (SUIVANT (translation :vect vecteur-V1)))
(REALISER-C s{i} (MAINTENIR (point-P1 SUR face-B1)) (EFFORT ((Fz > 15))))
(I = 2.0)
(TANTQUE (NON (VRF-SITUATION s{i})) FAIRE
  (COND ((VRF-SITUATION (face-F2 SUR face-B2))
         (CORRIGER (face-F1 SUR face-B1) (SUIVANT (Fx Fy 0)) (AMPLITUDE I / 2))
         (I = I / 2))
        (SINON (I = 0))))
(SUPPRIMER-C (face-F1 SUR face-B1) (SUIVANT (0 0 1)))
(REALISER-S (r-robot (TRANSLAT (0 0 -1) 20)))
(LACHER (r-robot SUR r3))
(REALISER-S (0 30 100 0 50 0))
"""


def annexe_a_mix(n: int) -> str:
    src = (ROOT / "examples" / "annexe-a" / "planifie.lmo").read_text(encoding="utf-8")
    body = src[src.index("(REALISER-S (r-robot SUR r0)"):src.index("(FIN-GEO)")]
    per = len(re.findall(r"^\(", body, re.M))
    return '(INIT-GEO "annexe-a.lmw")\n' + body * (n // per)


def all_forms_mix(n: int) -> str:
    per = 15  # instructions per block, nested ones included
    return '(INIT-GEO "annexe-a.lmw")\n' + "".join(ALL_FORMS.format(i=i) for i in range(n // per))


def throughput(text: str, repeat: int) -> dict:
    from lmobj.compiler import ast
    from lmobj.compiler.check import check
    from lmobj.compiler.diagnostics import Diagnostics
    from lmobj.compiler.parse import parse_program
    from lmobj.compiler.pipeline import load_world
    from lmobj.compiler.source import SourceFile

    source = SourceFile.from_text(str(WORLD.parent / "generated.lmo"), text)
    world = load_world(WORLD, Diagnostics())
    parse_times, check_times = [], []
    for _ in range(repeat + 1):  # the first run warms caches and is dropped
        diags = Diagnostics()
        t0 = time.perf_counter()
        program = parse_program(source, diags)
        t1 = time.perf_counter()
        check(program, world, diags)
        t2 = time.perf_counter()
        assert not diags.has_errors, [d.message for d in diags.sorted()[:3]]
        parse_times.append(t1 - t0)
        check_times.append(t2 - t1)
    n = sum(1 for _ in ast.walk_instructions(program.instructions))
    tokens = len(re.findall(r'"(?:[^"\\\n]|\\.)*"|[()]|[^\s()";]+', re.sub(r";[^\n]*", "", text)))
    p, c = statistics.median(parse_times[1:]), statistics.median(check_times[1:])
    return {"instructions": n, "tokens": tokens, "parse": p, "check": c, "rate": n / (p + c)}


def scaling(sizes: list[int], repeat: int) -> list[dict]:
    """Parse time per instruction by program size (the annexe-a mix): the parse as lmobjc runs it (the
    collector paused), the same with the collector running, and raw Lark (the grammar's parser building a
    plain tree, no AST) on the same folded text; medians of ``repeat`` runs after a warm-up."""
    import gc

    from lmobj.compiler.check import check
    from lmobj.compiler.diagnostics import Diagnostics
    from lmobj.compiler.parse import _parse_forms, parse_program
    from lmobj.compiler.pipeline import load_world
    from lmobj.compiler import ast
    from lmobj.compiler.names import fold_accents
    from lmobj.compiler.source import SourceFile
    from lmobj.grammar import build_parser

    raw = build_parser()
    world = load_world(WORLD, Diagnostics())
    out = []
    for n in sizes:
        text = annexe_a_mix(n)
        source = SourceFile.from_text(str(WORLD.parent / "generated.lmo"), text)
        folded = fold_accents(text)
        runs = {"parse": [], "parse, collector running": [], "raw Lark": [], "check": []}
        for k in range(repeat + 1):
            t0 = time.perf_counter()
            program = parse_program(source, Diagnostics())
            t1 = time.perf_counter()
            _parse_forms(source, Diagnostics(), whole="program", form="instruction")
            t2 = time.perf_counter()
            raw.parse(folded, start="program")
            t3 = time.perf_counter()
            diags = Diagnostics()
            check(program, world, diags)
            t4 = time.perf_counter()
            assert not diags.has_errors, [d.message for d in diags.sorted()[:3]]
            if k:
                runs["parse"].append(t1 - t0)
                runs["parse, collector running"].append(t2 - t1)
                runs["raw Lark"].append(t3 - t2)
                runs["check"].append(t4 - t3)
            gc.collect()
        count = sum(1 for _ in ast.walk_instructions(program.instructions))
        out.append({"instructions": count, **{key: statistics.median(v) / count * 1e6 for key, v in runs.items()}})
    return out


def whole_process(runs: int) -> dict:
    example = str(ROOT / "examples" / "annexe-a" / "simplifie.lmo")
    commands = {
        "python -c pass": ([sys.executable, "-c", "pass"], {}),
        "lmobjc --check --stop-after check (URDF cache warm)": (
            [sys.executable, "-m", "lmobj.compiler.cli", "--check", "--stop-after", "check", "-q", example], {}),
        "lmobjc --check --stop-after check (URDF cache off)": (
            [sys.executable, "-m", "lmobj.compiler.cli", "--check", "--stop-after", "check", "-q", example],
            {"LMOBJ_NO_CACHE": "1"}),
    }
    return median_wall_times(commands, runs, warm="lmobjc --check --stop-after check (URDF cache warm)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instructions", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--sizes", default=None,
                    help="comma-separated program sizes: print only the parse time per instruction by size")
    args = ap.parse_args()
    if args.sizes:
        print("| instructions | parse (µs/instr) | collector running (µs/instr) | raw Lark (µs/instr) | "
              "check (µs/instr) | parse + check / raw Lark |")
        print("|---:|---:|---:|---:|---:|---:|")
        for r in scaling([int(x) for x in args.sizes.split(",")], args.repeat):
            print(f"| {r['instructions']:,} | {r['parse']:.0f} | {r['parse, collector running']:.0f} | "
                  f"{r['raw Lark']:.0f} | {r['check']:.0f} | {(r['parse'] + r['check']) / r['raw Lark']:.2f} |")
        return
    print("| mix | instructions | tokens/instr | parse (s) | check (s) | instructions/s |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, make in (("annexe-a", annexe_a_mix), ("all-forms", all_forms_mix)):
        r = throughput(make(args.instructions), args.repeat)
        print(f"| {name} | {r['instructions']} | {r['tokens'] / r['instructions']:.1f} | {r['parse']:.3f} | "
              f"{r['check']:.3f} | {r['rate']:,.0f} |")
    print()
    print_times(whole_process(args.runs))


if __name__ == "__main__":
    main()
