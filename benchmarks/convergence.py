"""Mesh and time-step convergence of the contact force and the dropper forces.

    python benchmarks/convergence.py [--preset seed-350] [--dropper rod] > table.md

Runs the monolithic solver while halving the time step (at the preset's mesh) and the element
length (at the preset's time step), and prints markdown tables of the 0–20 Hz contact-force
statistics over the analysis section and of the force of the validation dropper (the middle
dropper of span 3), raw and low-pass filtered to 20 Hz. The table in docs/convergence.md is this
script's output.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from master.analysis import contact_statistics, default_section, lowpass  # noqa: E402
from models.coupling.monolithic import MonolithicSolver  # noqa: E402
from models.presets import load_preset  # noqa: E402


def row(preset, dropper: str) -> str:
    t0 = time.perf_counter()
    solver = MonolithicSolver(preset.with_dropper_model(dropper))
    r = solver.run()
    wall = time.perf_counter() - t0
    line = preset.catenary.line
    section = default_section(line.span_length, line.n_spans, r.position[0], r.position[-1])
    cf = contact_statistics(r.time, r.position, r.contact_force, section)
    span = 2 if line.n_spans > 3 else 0
    j = np.flatnonzero((r.dropper_span == span) & (r.dropper_index == len(line.dropper_positions) // 2))[0]
    raw = r.dropper_force[:, j]
    filt = lowpass(raw, float(r.time[1] - r.time[0]))
    sim = preset.simulation
    return (f"| {line.element_length:g} | {sim.time_step * 1e3:g} | {solver.catenary.n_dof} | {cf['mean']:.2f} | "
            f"{cf['std']:.2f} | {cf['max']:.1f} | {cf['min']:.1f} | {raw.mean():.2f} | {raw.max():.1f} | "
            f"{filt.max():.1f} | {filt.min():.1f} | {wall:.1f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="seed-350")
    parser.add_argument("--dropper", default="rod")
    parser.add_argument("--time-steps", type=float, nargs="+", default=[2e-3, 1e-3, 5e-4, 2.5e-4])
    parser.add_argument("--element-lengths", type=float, nargs="+")
    args = parser.parse_args()
    base = load_preset(args.preset)
    le0 = base.catenary.line.element_length
    lengths = args.element_lengths or [2 * le0, le0, le0 / 2, le0 / 4]
    head = ("| element (m) | dt (ms) | DOFs | F mean (N) | F σ (N) | F max (N) | F min (N) | "
            "dropper mean (N) | dropper max raw (N) | dropper max 20 Hz (N) | dropper min 20 Hz (N) | wall (s) |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|")
    sim = base.simulation
    print(f"{base.name}, {args.dropper} droppers, {sim.speed_kmh:g} km/h, {base.duration:g} s; contact force "
          "filtered to 0-20 Hz over the analysis section; dropper: middle dropper of span 3\n")
    print("Time step (mesh of the preset):\n\n" + head, flush=True)
    for dt in args.time_steps:
        print(row(base.replace(**{"simulation.time_step": dt}), args.dropper), flush=True)
    print("\nElement length (time step of the preset):\n\n" + head, flush=True)
    for le in lengths:
        print(row(base.replace(**{"catenary.line.element_length": le}), args.dropper), flush=True)


if __name__ == "__main__":
    main()
