"""Interleaved A/B timing of the monolithic solver: a git revision against the working tree.

    python benchmarks/ab_compare.py REV [--dropper rod] [--pairs 4] [--preset seed-350]

checks REV out into a temporary worktree and times the whole 8 s run of the preset in fresh
processes, alternating old and new, so that the machine's drift (±20 % over minutes on a shared
2-core machine) falls on both sides alike. Prints every pair and the medians.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBE = """
import sys, time
sys.path.insert(0, sys.argv[1])
from models.presets import load_preset
from models.coupling.monolithic import MonolithicSolver
solver = MonolithicSolver(load_preset(sys.argv[2]).replace(**{"simulation.dropper_model": sys.argv[3]}))
t = time.perf_counter()
solver.run()
print(time.perf_counter() - t)
"""


def _time(tree: Path, preset: str, dropper: str) -> float:
    out = subprocess.run([sys.executable, "-c", PROBE, str(tree), preset, dropper], check=True,
                         capture_output=True, text=True, cwd=tempfile.gettempdir())
    return float(out.stdout.strip())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="git revision to compare the working tree with")
    ap.add_argument("--dropper", default="rod", choices=("rod", "beam", "spring"))
    ap.add_argument("--preset", default="seed-350")
    ap.add_argument("--pairs", type=int, default=4)
    args = ap.parse_args()
    if subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", "-q", f"{args.rev}^{{commit}}"],
                      capture_output=True).returncode != 0:
        print(f"error: {args.rev!r} is not a git revision of {ROOT}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="pantocat-ab-") as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(old), args.rev], check=True)
        try:
            a, b = [], []
            for i in range(args.pairs):
                a.append(_time(old, args.preset, args.dropper))
                b.append(_time(ROOT, args.preset, args.dropper))
                print(f"pair {i + 1}: {args.rev} {a[-1]:.3f} s   working tree {b[-1]:.3f} s", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], check=False)
    ma, mb = statistics.median(a), statistics.median(b)
    print(f"median: {args.rev} {ma:.3f} s, working tree {mb:.3f} s ({100 * (mb / ma - 1):+.1f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
