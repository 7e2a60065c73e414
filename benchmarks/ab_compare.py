"""Interleaved A/B timing of a git revision against the working tree.

    python -m benchmarks.ab_compare REV [--command "run --dropper rod"] [--pairs 4] [--json ab.json]
    python -m benchmarks.ab_compare REV --monolithic [--dropper rod] [--preset seed-350] [--duration 8] [--pairs 4]

checks REV out into a temporary worktree and times, in fresh processes alternating old and new so
that the machine's drift (±20 % over minutes on a shared 2-core machine) falls on both sides alike:

- by default, the whole process ``python -m master COMMAND --quiet --out TMP --build-dir BUILD``
  (COMMAND defaults to ``run --dropper rod``; it must accept ``--quiet``, ``--out`` and
  ``--build-dir``), as wall time measured around it, with ``PYTHONPATH`` set to the tree and a
  temporary folder as working directory. Each tree's FMUs are built once into a folder of its own
  (``python -m master build-fmus --out BUILD``) before any timing;
- with ``--monolithic``, the monolithic solver's ``run()`` on the preset (``benchmarks/child.py``
  run by its path, which accepts both the ``models.coupling.monolithic`` and the older
  ``models.monolithic`` API).

Prints every pair, the medians and the ratio new / old.
"""
from __future__ import annotations

import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarks.common import DROPPERS, ROOT, machine_line, module_name, parser, write_json

CHILD = Path(__file__).resolve().with_name("child.py")


def _env(tree: Path) -> dict[str, str]:
    """The environment of a process running ``tree``'s code: only ``tree`` on PYTHONPATH."""
    return dict(os.environ, PYTHONPATH=str(tree))


def _run(cmd: list[str], tree: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True, cwd=cwd, env=_env(tree))
    if proc.returncode != 0:
        raise RuntimeError(f"{shlex.join(cmd[1:])} (PYTHONPATH={tree}) failed:\n{proc.stderr.strip()[-2000:]}")
    return proc


def time_command(tree: Path, command: list[str], work: Path, build: Path, tag: str) -> float:
    """Wall time of ``python -m master COMMAND`` running ``tree``, in a fresh process."""
    out = Path(tempfile.mkdtemp(prefix=f"out-{tag}-", dir=work)) / "results"
    cmd = [sys.executable, "-m", "master", *command, "--quiet", "--out", str(out), "--build-dir", str(build)]
    t0 = time.perf_counter()
    _run(cmd, tree, work)
    return time.perf_counter() - t0


def time_monolithic(tree: Path, preset: str, dropper: str, duration: float | None, work: Path) -> dict[str, Any]:
    """The monolithic solver's ``run()`` for ``tree`` in a fresh process: ``benchmarks.child``'s record."""
    cmd = [sys.executable, str(CHILD), "--mode", "monolithic", "--preset", preset, "--dropper", dropper]
    if duration:
        cmd += ["--duration", repr(duration)]
    proc = _run(cmd, tree, work)
    return dict(json.loads(proc.stdout.strip().splitlines()[-1]))


def main() -> int:
    ap = parser(__doc__)
    ap.add_argument("rev", help="git revision to compare the working tree with")
    ap.add_argument("--command", default="run --dropper rod",
                    help="the `python -m master` command to time (default job)")
    ap.add_argument("--monolithic", action="store_true", help="time the monolithic solver's run() instead")
    ap.add_argument("--dropper", default="rod", choices=DROPPERS, help="dropper model (--monolithic)")
    ap.add_argument("--preset", default="seed-350", help="preset (--monolithic)")
    ap.add_argument("--duration", type=float, help="simulated time, s (--monolithic; default: the preset's)")
    ap.add_argument("--pairs", type=int, default=4, help="old/new pairs to time")
    args = ap.parse_args()
    if subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", "-q", f"{args.rev}^{{commit}}"],
                      check=False, capture_output=True).returncode != 0:
        print(f"error: {args.rev!r} is not a git revision of {ROOT}", file=sys.stderr)
        return 2
    command = shlex.split(args.command)
    job = (f"monolithic run(), {args.preset}, {args.dropper} droppers"
           + (f", {args.duration:g} s" if args.duration else "") if args.monolithic
           else f"python -m master {args.command} (whole process)")
    print(machine_line())
    print(f"job: {job}; {args.rev} against the working tree {ROOT}, {args.pairs} pairs", flush=True)
    pairs: list[dict[str, Any]] = []
    build_seconds: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="pantocat-ab-") as tmp:
        work = Path(tmp)
        old = work / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(old), args.rev], check=True)
        try:
            trees = {"old": old, "new": ROOT}
            timer: Callable[[str], dict[str, Any]]
            if args.monolithic:
                def timer(side: str) -> dict[str, Any]:
                    rec = time_monolithic(trees[side], args.preset, args.dropper, args.duration, work)
                    return {"seconds": rec["run"], **rec}
            else:
                builds = {side: work / f"build-{side}" for side in trees}
                for side, tree in trees.items():          # built once, before any timing
                    print(f"building the FMUs of {'the working tree' if side == 'new' else args.rev} "
                          f"into {builds[side]}", flush=True)
                    t0 = time.perf_counter()
                    _run([sys.executable, "-m", "master", "build-fmus", "--out", str(builds[side])], tree, work)
                    build_seconds[side] = time.perf_counter() - t0

                def timer(side: str) -> dict[str, Any]:
                    return {"seconds": time_command(trees[side], command, work, builds[side], side)}
            for i in range(args.pairs):
                a, b = timer("old"), timer("new")
                pair: dict[str, Any] = {"old": a.pop("seconds"), "new": b.pop("seconds")}
                if a or b:                                # the children's records (--monolithic)
                    pair["runs"] = {"old": a, "new": b}
                pairs.append(pair)
                print(f"pair {i + 1}: {args.rev} {pairs[-1]['old']:.3f} s   working tree {pairs[-1]['new']:.3f} s",
                      flush=True)
        except RuntimeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)], check=False)
    mo, mn = statistics.median(p["old"] for p in pairs), statistics.median(p["new"] for p in pairs)
    ratio = mn / mo
    print(f"median: {args.rev} {mo:.3f} s, working tree {mn:.3f} s, ratio new/old {ratio:.3f} "
          f"({100 * (ratio - 1):+.1f} %)")
    results: dict[str, Any] = {"rev": args.rev, "job": job, "mode": "monolithic" if args.monolithic else "command"}
    if args.monolithic:
        results.update(preset=args.preset, dropper=args.dropper, duration=args.duration)
    else:
        results.update(command=["python", "-m", "master", *command], fmu_build_seconds=build_seconds)
    results.update(pairs=pairs, median_old=mo, median_new=mn, ratio_new_old=ratio)
    write_json(args.json, module_name(__file__), results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
