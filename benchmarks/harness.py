"""Performance harness: the seed paper's case (seed-350, 8 s at 350 km/h) for every dropper model,
through the FMU co-simulation and the monolithic solver; the paper's method (BDF) as baseline;
linear scaling to an 80-span line; peak memory.

    python benchmarks/harness.py [--repeat 3] [--skip-bdf] [--skip-scaling]

Every timed run is a fresh subprocess (so that peak memory is the run's own); figures are medians
over the repeats, taken in this one invocation. The results and this command go in
benchmarks/RESULTS.md.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CHILD = r'''
import json, resource, sys, time
sys.path.insert(0, {root!r})
from models.presets import load_preset
mode, dropper, spans, duration = {mode!r}, {dropper!r}, {spans!r}, {duration!r}
preset = load_preset("seed-350")
changes = {{}}
if spans:
    changes["catenary.line.n_spans"] = spans
if duration:
    changes["simulation.duration"] = duration
preset = preset.replace(**changes)
t0 = time.perf_counter()
if mode == "monolithic":
    from models.coupling.monolithic import MonolithicSolver
    result = MonolithicSolver(preset.with_dropper_model(dropper)).run()
else:
    from master.run import run_fmus
    result = run_fmus(preset.replace(**{{"simulation.dropper_model": dropper}}))
wall = time.perf_counter() - t0
print(json.dumps({{"wall": wall, "loop": result.wall_time, "simulated": result.simulated_time,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
'''


def child(mode: str, dropper: str, spans: int | None = None, duration: float | None = None) -> dict:
    code = CHILD.format(root=str(ROOT), mode=mode, dropper=dropper, spans=spans, duration=duration)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def median_runs(mode, dropper, repeat, **kw):
    runs = [child(mode, dropper, **kw) for _ in range(repeat)]
    return {"wall": statistics.median(r["wall"] for r in runs), "walls": [r["wall"] for r in runs],
            "simulated": runs[0]["simulated"], "rss_mb": max(r["rss_mb"] for r in runs)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--skip-bdf", action="store_true")
    parser.add_argument("--skip-scaling", action="store_true")
    args = parser.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.processor() or 'cpu'}, "
          f"Python {platform.python_version()}, {platform.platform()}")
    print("case: seed-350, 8 s at 350 km/h, time step 1 ms; wall = the whole run in a fresh process "
          "(model build, static start, stepping, results); median of "
          f"{args.repeat}\n")
    from master.fmu import build_fmus
    build_fmus()                                      # built once, outside the timings
    rows = {}
    print("| dropper | solver | median wall (s) | runs (s) | real-time factor | peak memory (MB) |")
    print("|---|---|---|---|---|---|")
    for dropper in ("rod", "beam", "spring"):
        for mode in ("fmu", "monolithic"):
            r = median_runs(mode, dropper, args.repeat)
            rows[(dropper, mode)] = r
            print(f"| {dropper} | {'FMU co-simulation' if mode == 'fmu' else 'monolithic'} | {r['wall']:.2f} | "
                  f"{', '.join(f'{w:.2f}' for w in r['walls'])} | {r['wall'] / r['simulated']:.3f} | "
                  f"{r['rss_mb']:.0f} |", flush=True)
    rod, beam, spring = (rows[(d, "fmu")]["wall"] for d in ("rod", "beam", "spring"))
    print("\nratios (FMU co-simulation):")
    print(f"  beam / rod   {beam / rod:.2f}   (target <= 1.2)")
    print(f"  spring / rod {spring / rod:.2f}   (target <= 1.0)")
    for d in ("rod", "beam", "spring"):
        print(f"  {d}: co-simulation / monolithic {rows[(d, 'fmu')]['wall'] / rows[(d, 'monolithic')]['wall']:.2f}"
              "   (target <= 1.3)")
    if not args.skip_scaling:
        a = median_runs("monolithic", "rod", args.repeat, spans=20, duration=2.0)
        b = median_runs("monolithic", "rod", args.repeat, spans=80, duration=2.0)
        ratio = (b["wall"] / b["simulated"]) / (a["wall"] / a["simulated"])
        print(f"\nscaling, monolithic rod, 2 s simulated: 20 spans {a['wall']:.2f} s, 80 spans {b['wall']:.2f} s "
              f"(peak {b['rss_mb']:.0f} MB): ratio per simulated second {ratio:.2f}   (target <= 4.4)")
    if not args.skip_bdf:
        from benchmarks.bdf_baseline import bdf_run, ours
        from models.presets import load_preset
        preset = load_preset("seed-350")
        _, f_ours, w_ours = ours(preset, "rod", 0.5)
        for rtol in (1e-3, 1e-5):
            _, f_bdf, w_bdf, stats = bdf_run(preset, "rod", 0.5, rtol)
            rms = float(((f_bdf - f_ours) ** 2).mean() ** 0.5)
            print(f"\nBDF baseline, 0.5 s window, lumped mass, rtol {rtol:g}: BDF {w_bdf:.2f} s, ours {w_ours:.2f} s, "
                  f"ratio {w_bdf / w_ours:.0f}x (target >= 100); contact force RMS difference {rms:.2f} N; {stats}")


if __name__ == "__main__":
    main()
