"""Co-simulation through the FMUs against the monolithic solver, for a range of exchange periods.

    python -m benchmarks.cosim_accuracy [--preset en50318-2002 --speed 300 --duration 4] [--json cosim.json]

Reference: the monolithic solver at the preset's time step. Rows:
- implicit, Gauss–Seidel / Jacobi: internal step = exchange period h, the pantograph solves the
  contact against the catenary's affine next-step model; the Jacobi catenary takes the force
  extrapolated linearly from the last two exchanges, or ("force held") the force of t_n, as
  fixed-step importers such as libcosim give it;
- explicit, Gauss–Seidel: internal step = the preset's, h = k internal steps, the pantograph sees the
  wire extrapolated from its exchanged height and velocity.
Prints a markdown table of relative differences of the 0–20 Hz contact-force statistics over the
analysis section, and the wall time.
"""
from __future__ import annotations

from typing import Any

from benchmarks.common import module_name, parser, write_json
from master.analysis import contact_statistics, default_section
from master.cosim import CouplingOptions
from master.run import run_fmus
from models.coupling.monolithic import MonolithicSolver
from models.presets import load_preset

STATS = ("mean", "std", "max", "min")


def stats(result, preset) -> dict[str, float]:
    line = preset.catenary.line
    section = default_section(line.span_length, line.n_spans, result.position[0], result.position[-1])
    return contact_statistics(result.time, result.position, result.contact_force, section)


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--preset", default="en50318-2002", help="shipped preset name or TOML file")
    ap.add_argument("--speed", type=float, help="km/h (default: the preset's)")
    ap.add_argument("--duration", type=float, help="simulated time, s (default: the preset's)")
    ap.add_argument("--periods-ms", type=float, nargs="+", default=[0.25, 0.5, 1.0, 2.0, 5.0],
                    help="exchange periods, ms")
    args = ap.parse_args()
    preset = load_preset(args.preset)
    changes: dict[str, Any] = {}
    if args.speed:
        changes["simulation.speed_kmh"] = args.speed
    if args.duration:
        changes["simulation.duration"] = args.duration
    preset = preset.replace(**changes)
    dt = preset.simulation.time_step
    ref_result = MonolithicSolver(preset).run()
    ref = stats(ref_result, preset)
    print(f"{preset.name}, {preset.simulation.speed_kmh:g} km/h, {preset.duration:g} s, "
          f"{preset.simulation.dropper_model} droppers; reference: monolithic at dt = {dt * 1e3:g} ms: "
          f"mean {ref['mean']:.2f} N, σ {ref['std']:.2f} N, max {ref['max']:.1f} N "
          f"(wall {ref_result.wall_time:.1f} s)\n")
    print("| coupling | h (ms) | internal step (ms) | mean | σ | max | min | wall (s) |")
    print("|---|---|---|---|---|---|---|---|")
    results: dict[str, Any] = {
        "preset": preset.name, "speed_kmh": preset.simulation.speed_kmh, "duration": preset.duration,
        "dropper": preset.simulation.dropper_model,
        "reference": {"solver": "monolithic", "time_step": dt, "wall": ref_result.wall_time, **ref}, "rows": []}

    def row(label: str, internal: float, options: CouplingOptions) -> None:
        p = preset.replace(**{"simulation.time_step": internal})
        r = run_fmus(p, options=options)
        s = stats(r, p)
        rel = {k: 100 * (s[k] - ref[k]) / abs(ref[k]) for k in STATS}
        h = options.exchange_period
        assert h is not None
        results["rows"].append({"coupling": label, "exchange_period": h, "internal_step": internal,
                                "explicit": options.explicit, "method": options.coupling, "statistics": s,
                                "relative_difference_pct": rel, "wall": r.wall_time})
        print(f"| {label} | {h * 1e3:g} | {internal * 1e3:g} | {rel['mean']:+.2f} % | {rel['std']:+.2f} % | "
              f"{rel['max']:+.2f} % | {rel['min']:+.2f} % | {r.wall_time:.1f} |", flush=True)

    for h_ms in args.periods_ms:
        h = h_ms * 1e-3
        row("implicit, Gauss–Seidel", h, CouplingOptions(exchange_period=h))
        row("implicit, Jacobi", h, CouplingOptions(exchange_period=h, coupling="jacobi"))
        row("implicit, Jacobi, force held", h, CouplingOptions(exchange_period=h, coupling="jacobi",
                                                               extrapolate=False))
        if h >= dt - 1e-12 and abs(round(h / dt) * dt - h) < 1e-9:
            row("explicit, Gauss–Seidel", dt, CouplingOptions(exchange_period=h, explicit=True))
    write_json(args.json, module_name(__file__), results)


if __name__ == "__main__":
    main()
