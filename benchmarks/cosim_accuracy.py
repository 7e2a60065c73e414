"""Co-simulation through the FMUs against the monolithic solver, for a range of exchange periods.

    python benchmarks/cosim_accuracy.py [--preset en50318-2002 --speed 300 --duration 4]

Reference: the monolithic solver at the preset's time step. Rows:
- implicit, Gauss–Seidel / Jacobi: internal step = exchange period h, the pantograph solves the
  contact against the catenary's affine next-step model;
- explicit, Gauss–Seidel: internal step = the preset's, h = k internal steps, the pantograph sees the
  wire extrapolated from its exchanged height and velocity.
Prints a markdown table of relative differences of the 0–20 Hz contact-force statistics over the
analysis section, and the wall time.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from master.analysis import contact_statistics, default_section  # noqa: E402
from master.run import run_fmus  # noqa: E402
from models.coupling.monolithic import MonolithicSolver  # noqa: E402
from models.presets import load_preset  # noqa: E402


def stats(result, preset):
    line = preset.catenary.line
    section = default_section(line.span_length, line.n_spans, result.position[0], result.position[-1])
    return contact_statistics(result.time, result.position, result.contact_force, section)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="en50318-2002")
    parser.add_argument("--speed", type=float)
    parser.add_argument("--duration", type=float)
    parser.add_argument("--periods-ms", type=float, nargs="+", default=[0.25, 0.5, 1.0, 2.0, 5.0])
    args = parser.parse_args()
    preset = load_preset(args.preset)
    changes = {}
    if args.speed:
        changes["simulation.speed_kmh"] = args.speed
    if args.duration:
        changes["simulation.duration"] = args.duration
    preset = preset.replace(**changes)
    dt = preset.simulation.time_step
    ref_result = MonolithicSolver(preset).run()
    ref = stats(ref_result, preset)
    print(f"{preset.name}, {preset.simulation.speed_kmh:g} km/h, {preset.duration:g} s, rod droppers; reference: "
          f"monolithic at dt = {dt * 1e3:g} ms: mean {ref['mean']:.2f} N, σ {ref['std']:.2f} N, "
          f"max {ref['max']:.1f} N (wall {ref_result.wall_time:.1f} s)\n")
    print("| coupling | h (ms) | internal step (ms) | mean | σ | max | min | wall (s) |")
    print("|---|---|---|---|---|---|---|---|")

    def row(label, h, internal, **kw):
        p = preset.replace(**{"simulation.time_step": internal})
        r = run_fmus(p, h, **kw)
        s = stats(r, p)
        rel = {k: 100 * (s[k] - ref[k]) / abs(ref[k]) for k in ("mean", "std", "max", "min")}
        print(f"| {label} | {h * 1e3:g} | {internal * 1e3:g} | {rel['mean']:+.2f} % | {rel['std']:+.2f} % | "
              f"{rel['max']:+.2f} % | {rel['min']:+.2f} % | {r.wall_time:.1f} |", flush=True)

    for h_ms in args.periods_ms:
        h = h_ms * 1e-3
        row("implicit, Gauss–Seidel", h, h)
        row("implicit, Jacobi", h, h, coupling="jacobi")
        if h >= dt - 1e-12 and abs(round(h / dt) * dt - h) < 1e-9:
            row("explicit, Gauss–Seidel", h, dt, explicit=True)


if __name__ == "__main__":
    main()
