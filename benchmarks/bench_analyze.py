"""Time and peak memory of ``doe analyze`` on a large runs table (issue 13: 100 000 runs x 6 factors).

    python benchmarks/bench_analyze.py [--runs 100000] [--factors 6] [--repeat 3] [--base DIR]
        [--small] [--json-only | --text-only]

Writes a seeded runs table (a quadratic surface plus noise, 10 % of the runs repeated
so there is pure error) to a temporary CSV and runs ``python -m graindoe analyze`` on it
(the full quadratic, the fit summary, Box-Cox, diagnostics; text and ``--json``) in a
child process, as a user would. Prints, per case, the best of ``--repeat`` runs of the
child's CPU time (user + system: the wall time on a shared machine says more about the
other jobs than about this one), its wall time and its peak resident memory
(``ru_maxrss``).

``--base DIR`` runs the same commands against another checkout of the toolkit in the
same session, interleaved with this one (old, new, old, new, ...), so both see the same
machine load: e.g. ``git worktree add /tmp/old <commit>`` then ``--base /tmp/old``.
``--small`` adds the source's Table 4 (27 runs, experiments/data/winnower_table4.csv) and
``doe --help``: start-up cost, where imports dominate.

Each child compiles the project's modules once into its own bytecode cache (a user's
install has one; this project's shell sets PYTHONDONTWRITEBYTECODE, which would charge
every run ~0.06 s of compiling). The goals are in the issue and in docs/analysis.md.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[1]
TABLE4 = HERE / "experiments" / "data" / "winnower_table4.csv"


def make_table(path: Path, runs: int, k: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, (runs, k))
    x[: runs // 10] = x[runs // 10: 2 * (runs // 10)]  # replicated settings: pure error
    y = 50 + x @ np.arange(1, k + 1) - (x ** 2).sum(axis=1) * 3 + 2 * x[:, 0] * x[:, 1]
    y += rng.normal(0.0, 1.0, runs)
    names = [f"x{j + 1}" for j in range(k)]
    with open(path, "w") as fh:
        fh.write(",".join(names + ["y"]) + "\n")
        np.savetxt(fh, np.column_stack([x, y]), delimiter=",", fmt="%.10g")


def run_once(args: list[str], code: Path, cache: Path) -> tuple[float, float, float]:
    """(CPU s, wall s, peak RSS MB) of ``python -m graindoe ARGS`` run from ``code``."""
    module = "graindoe" if (code / "graindoe" / "cli.py").is_file() else "doe"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(PYTHONPATH=str(code), PYTHONPYCACHEPREFIX=str(cache))
    # a fresh fork per run: ru_maxrss of RUSAGE_CHILDREN is the largest child so far, so
    # each run is measured by a small wrapper process of its own
    wrapper = ("import resource, subprocess, sys, time\n"
               "t = time.perf_counter()\n"
               "p = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)\n"
               "w = time.perf_counter() - t\n"
               "u = resource.getrusage(resource.RUSAGE_CHILDREN)\n"
               "print(p.returncode, u.ru_utime + u.ru_stime, w, u.ru_maxrss / 1024.0)\n"
               "sys.stderr.write(p.stderr[-400:])\n")
    proc = subprocess.run([sys.executable, "-c", wrapper, sys.executable, "-m", module, *args],
                          env=env, cwd=code, capture_output=True, text=True)
    rc, cpu, wall, mb = proc.stdout.split()
    if int(rc) not in (0,):
        raise SystemExit(f"doe {' '.join(args)} failed ({rc}) in {code}: {proc.stderr.strip()}")
    return float(cpu), float(wall), float(mb)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=100_000)
    ap.add_argument("--factors", type=int, default=6)
    ap.add_argument("--repeat", type=int, default=3, help="runs per case and checkout; the best is shown")
    ap.add_argument("--base", type=Path, default=None, help="another checkout to measure interleaved with this one")
    ap.add_argument("--code", type=Path, default=HERE, help="checkout of the toolkit to run (default: this one)")
    ap.add_argument("--small", action="store_true", help="also the 27-run Table 4 and doe --help")
    part = ap.add_mutually_exclusive_group()
    part.add_argument("--json-only", action="store_true")
    part.add_argument("--text-only", action="store_true")
    args = ap.parse_args(argv)
    trees = [("new", args.code.resolve())] + ([("old", args.base.resolve())] if args.base else [])
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "big.csv"
        make_table(csv, args.runs, args.factors)
        big = ["analyze", str(csv), "--response", "y"]
        cases = []
        if not args.json_only:
            cases.append((f"analyze, {args.runs} x {args.factors}, text", big))
        if not args.text_only:
            cases.append((f"analyze, {args.runs} x {args.factors}, --json", big + ["--json"]))
        if args.small:
            cases.append(("analyze, Table 4 (27 runs)", ["analyze", str(TABLE4), "--response", "removal_rate"]))
            cases.append(("doe --help", ["--help"]))
        best: dict = {}
        for _ in range(args.repeat):
            for label, cmd in cases:
                for name, code in trees:
                    cache = Path(tmp) / f"pyc_{name}"
                    if not cache.exists():  # compile once, outside the timing
                        run_once(["analyze", str(TABLE4), "--response", "removal_rate", "--json"], code, cache)
                    got = run_once(cmd, code, cache)
                    old = best.get((label, name))
                    best[(label, name)] = got if old is None or got[0] < old[0] else old
    print(f"doe analyze benchmark: best of {args.repeat} (CPU = user + system of the child; peak RSS = ru_maxrss)")
    print(f"{'case':<38}{'code':>5}{'CPU s':>8}{'wall s':>8}{'peak MB':>9}")
    for label, _ in cases:
        for name, _code in trees:
            cpu, wall, mb = best[(label, name)]
            print(f"{label:<38}{name:>5}{cpu:>8.2f}{wall:>8.2f}{mb:>9.0f}")
    print("code: " + ", ".join(f"{name} = {code}" for name, code in trees))
    return 0


if __name__ == "__main__":
    sys.exit(main())
