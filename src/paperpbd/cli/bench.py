"""Run the benchmark suite (bench/ in a source checkout): every case for every method,
one after the other, JIT warmed first; writes results.md, results.json and
speed-against-error plots (PNG) to --out.  --quick takes about 80 s on 2 cores."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from paperpbd.errors import PaperpbdError

#: the repository root, where bench/ lives (bench is not installed with the package)
REPO_ROOT = Path(__file__).resolve().parents[3]


def add_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true",
                        help="1k and 10k vertices, two budgets, short caps (< 2 minutes)")
    parser.add_argument("--out", type=Path, default=Path("out/bench"),
                        help="output folder (default out/bench)")
    parser.add_argument("--methods", nargs="+", metavar="NAME",
                        help="methods to run (default: all solvers, jacobi, scipy-lsq, pypbd)")
    parser.add_argument("--sizes", nargs="+", choices=["1k", "10k", "100k"],
                        help="sheet sizes (default: quick 1k 10k, full 1k 10k 100k)")
    parser.add_argument("--cases", nargs="+",
                        choices=["drag", "drag-irregular", "point-drag",
                                 "point-drag-isometric", "relax", "relax-irregular", "shape"],
                        help="cases to run (default: all of the run's; 'drag' and 'relax' "
                        "also name every drag / relax case of the run)")
    parser.add_argument("--relax-cap", type=float, metavar="S",
                        help="seconds a relax run may take (default: quick 0.75, full 15)")


def run(args: argparse.Namespace) -> int:
    if not (REPO_ROOT / "bench" / "runner.py").is_file():
        raise PaperpbdError(f"bench/ not found under {REPO_ROOT}: the benchmark runs from a "
                            "source checkout of paperpbd")
    if str(REPO_ROOT) not in sys.path:
        sys.path.insert(0, str(REPO_ROOT))
    from bench import report
    from bench.methods import method_names
    from bench.runner import run_bench

    from paperpbd.cli.outputs import Out, check_outputs

    known = set(method_names())
    unknown = [m for m in args.methods or () if m not in known]
    if unknown:
        raise PaperpbdError(f"--methods: unknown {', '.join(unknown)} (valid: "
                            f"{', '.join(sorted(known))})")
    if args.relax_cap is not None and not 0 < args.relax_cap < float("inf"):
        # inf: a method that stalls would run for ever
        raise PaperpbdError(f"--relax-cap must be a finite number of seconds > 0, got "
                            f"{args.relax_cap}")
    check_outputs([Out("--out", args.out, folder=True)], [])

    results = run_bench(quick=args.quick, methods=args.methods, sizes=args.sizes,
                        cases_wanted=args.cases, relax_cap=args.relax_cap,
                        log=lambda line: print(line, flush=True))
    for path in report.write(results, args.out):
        print(f"wrote {path}")
    return 0
