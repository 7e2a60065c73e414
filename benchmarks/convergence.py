"""Mesh and time-step convergence of the contact force and the dropper forces.

    python -m benchmarks.convergence [--preset seed-350] [--dropper rod] [--json convergence.json] > table.md

Runs the monolithic solver while halving the time step (at the preset's mesh) and the element
length (at the preset's time step), and prints markdown tables of the 0–20 Hz contact-force
statistics over the analysis section and of the force of the validation dropper (the middle
dropper of span 3), raw and low-pass filtered to 20 Hz. The table in docs/convergence.md is this
script's output.
"""
from __future__ import annotations

import time
from typing import Any

import numpy as np

from benchmarks.common import case_parser, module_name, write_json
from master.analysis import contact_statistics, default_section, lowpass
from models.coupling.monolithic import MonolithicSolver
from models.presets import load_preset

HEAD = ("| element (m) | dt (ms) | DOFs | F mean (N) | F σ (N) | F max (N) | F min (N) | "
        "dropper mean (N) | dropper max raw (N) | dropper max 20 Hz (N) | dropper min 20 Hz (N) | wall (s) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|")


def run_case(preset, dropper: str) -> dict[str, Any]:
    """One monolithic run: the contact-force statistics and the validation dropper's force."""
    t0 = time.perf_counter()
    solver = MonolithicSolver(preset.with_dropper_model(dropper))
    r = solver.run()
    wall = time.perf_counter() - t0
    line = preset.catenary.line
    section = default_section(line.span_length, line.n_spans, r.position[0], r.position[-1])
    cf = contact_statistics(r.time, r.position, r.contact_force, section)
    span = 2 if line.n_spans > 3 else 0
    lay = r.layout
    j = np.flatnonzero((lay.dropper_span == span) & (lay.dropper_index == len(line.dropper_positions) // 2))[0]
    raw = r.dropper_force[:, j]
    filt = lowpass(raw, float(r.time[1] - r.time[0]))
    return {"element_length": line.element_length, "time_step": preset.simulation.time_step,
            "n_dof": solver.catenary.n_dof, "contact_force": {k: float(v) for k, v in cf.items()},
            "dropper": {"span": span, "mean": float(raw.mean()), "max_raw": float(raw.max()),
                        "max_20hz": float(filt.max()), "min_20hz": float(filt.min())},
            "wall": wall}


def format_row(c: dict[str, Any]) -> str:
    cf, d = c["contact_force"], c["dropper"]
    return (f"| {c['element_length']:g} | {c['time_step'] * 1e3:g} | {c['n_dof']} | {cf['mean']:.2f} | "
            f"{cf['std']:.2f} | {cf['max']:.1f} | {cf['min']:.1f} | {d['mean']:.2f} | {d['max_raw']:.1f} | "
            f"{d['max_20hz']:.1f} | {d['min_20hz']:.1f} | {c['wall']:.1f} |")


def main() -> None:
    parser = case_parser(__doc__)
    parser.add_argument("--time-steps", type=float, nargs="+", default=[2e-3, 1e-3, 5e-4, 2.5e-4],
                        help="time steps of the first table, s")
    parser.add_argument("--element-lengths", type=float, nargs="+",
                        help="element lengths of the second table, m (default: 2, 1, 1/2, 1/4 x the preset's)")
    parser.add_argument("--duration", type=float, help="simulated time, s (default: the preset's)")
    args = parser.parse_args()
    base = load_preset(args.preset)
    if args.duration:
        base = base.replace(**{"simulation.duration": args.duration})
    le0 = base.catenary.line.element_length
    lengths = args.element_lengths or [2 * le0, le0, le0 / 2, le0 / 4]
    sim = base.simulation
    print(f"{base.name}, {args.dropper} droppers, {sim.speed_kmh:g} km/h, {base.duration:g} s; contact force "
          "filtered to 0-20 Hz over the analysis section; dropper: middle dropper of span 3\n")
    results: dict[str, Any] = {"preset": base.name, "dropper": args.dropper, "speed_kmh": sim.speed_kmh,
                               "duration": base.duration, "time_step": [], "element_length": []}
    print("Time step (mesh of the preset):\n\n" + HEAD, flush=True)
    for dt in args.time_steps:
        c = run_case(base.replace(**{"simulation.time_step": dt}), args.dropper)
        results["time_step"].append(c)
        print(format_row(c), flush=True)
    print("\nElement length (time step of the preset):\n\n" + HEAD, flush=True)
    for le in lengths:
        c = run_case(base.replace(**{"catenary.line.element_length": le}), args.dropper)
        results["element_length"].append(c)
        print(format_row(c), flush=True)
    write_json(args.json, module_name(__file__), results)


if __name__ == "__main__":
    main()
