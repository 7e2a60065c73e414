"""Wall time of the monolithic solver on the seed paper's case: seed-350, 8 s at 350 km/h.

    python -m benchmarks.bench_monolithic [--repeat 3] [--dropper rod] [--time-step 5e-4] [--json bench.json]

Prints the median wall time over the repeats, the real-time factor and the per-step cost, with the
machine it ran on. The seed paper needed 1444 s (rod) and 2545 s (beam) of CPU time for this case.
"""
from __future__ import annotations

import statistics
import time
from typing import Any

from benchmarks.common import DROPPERS, machine_line, module_name, parser, write_json
from models.coupling.monolithic import MonolithicSolver
from models.presets import load_preset


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--repeat", type=int, default=3, help="runs per dropper model (the median is reported)")
    ap.add_argument("--dropper", nargs="+", default=["rod"], choices=DROPPERS, help="dropper models")
    ap.add_argument("--time-step", type=float, help="time step, s (default: the preset's)")
    ap.add_argument("--duration", type=float, help="simulated time, s (default: the preset's)")
    ap.add_argument("--preset", default="seed-350", help="shipped preset name or TOML file")
    args = ap.parse_args()
    preset = load_preset(args.preset)
    changes: dict[str, Any] = {}
    if args.time_step:
        changes["simulation.time_step"] = args.time_step
    if args.duration:
        changes["simulation.duration"] = args.duration
    preset = preset.replace(**changes)
    sim = preset.simulation
    print(machine_line())
    print(f"case: {preset.name}, {preset.duration:g} s at {sim.speed_kmh:g} km/h, "
          f"time step {sim.time_step:g} s, monolithic solver")
    rows = []
    for dropper in args.dropper:
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            solver = MonolithicSolver(preset.with_dropper_model(dropper))
            result = solver.run()
            walls.append(time.perf_counter() - t0)
        med = statistics.median(walls)
        row = {"dropper": dropper, "n_dof": solver.catenary.n_dof, "n_steps": solver.n_steps, "walls": walls,
               "median_wall": med, "real_time_factor": med / result.simulated_time,
               "us_per_step": 1e6 * med / solver.n_steps}
        rows.append(row)
        print(f"{dropper:6s} DOFs {row['n_dof']:5d}  steps {row['n_steps']:6d}  "
              f"median wall {med:6.2f} s (runs: {', '.join(f'{w:.2f}' for w in walls)})  "
              f"real-time factor {row['real_time_factor']:.3f}  {row['us_per_step']:.0f} us/step")
    write_json(args.json, module_name(__file__), {
        "preset": preset.name, "duration": preset.duration, "speed_kmh": sim.speed_kmh,
        "time_step": sim.time_step, "repeat": args.repeat, "solver": "monolithic", "rows": rows})


if __name__ == "__main__":
    main()
