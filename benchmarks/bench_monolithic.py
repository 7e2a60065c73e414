"""Wall time of the monolithic solver on the seed paper's case: seed-350, 8 s at 350 km/h.

    python benchmarks/bench_monolithic.py [--repeat 3] [--dropper rod] [--time-step 5e-4]

Prints the median wall time over the repeats, the real-time factor and the per-step cost, with the
machine it ran on. The seed paper needed 1444 s (rod) and 2545 s (beam) of CPU time for this case.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from models.coupling.monolithic import MonolithicSolver  # noqa: E402
from models.presets import load_preset  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--dropper", nargs="+", default=["rod"], choices=["rod", "beam", "spring"])
    parser.add_argument("--time-step", type=float)
    parser.add_argument("--preset", default="seed-350")
    args = parser.parse_args()
    preset = load_preset(args.preset)
    if args.time_step:
        preset = preset.replace(**{"simulation.time_step": args.time_step})
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_implementation()} "
          f"{platform.python_version()}, {platform.platform()}")
    print(f"case: {preset.name}, {preset.duration:g} s at {preset.simulation.speed_kmh:g} km/h, "
          f"time step {preset.simulation.time_step:g} s, monolithic solver")
    for dropper in args.dropper:
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            solver = MonolithicSolver(preset.with_dropper_model(dropper))
            result = solver.run()
            walls.append(time.perf_counter() - t0)
        med = statistics.median(walls)
        print(f"{dropper:6s} DOFs {solver.catenary.n_dof:5d}  steps {solver.n_steps:6d}  "
              f"median wall {med:6.2f} s (runs: {', '.join(f'{w:.2f}' for w in walls)})  "
              f"real-time factor {med / result.simulated_time:.3f}  "
              f"{1e6 * med / solver.n_steps:.0f} us/step")


if __name__ == "__main__":
    main()
