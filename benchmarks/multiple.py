"""Multiple traction: contact-force statistics of the leading and trailing pantograph against spacing.

    python -m benchmarks.multiple [--json results/multiple.json] [--figure docs/multiple.png] > table.md

For each line and speed, runs the monolithic solver (which the FMU co-simulation reproduces to
1e-6 N, tests/fmus/test_fmus.py) with one pantograph and with two identical pantographs at each
spacing, every run lasting until the last pantograph reaches the last support (the leading one
runs on past the line's end), and prints the 0–20 Hz mean, σ, max and min and the contact loss of
each pantograph over its own default analysis section, the largest uplift at a support during its
passage, and the wall time. The tables and the figure of docs/multiple.md are this script's output.
"""
from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from benchmarks.common import command_line, machine_line, module_name, parser, write_json

#: (preset, speeds in km/h): EN 50318's reference line at its two speeds, the seed paper's line
CASES = (("en50318-2002", (250.0, 300.0)), ("seed-350", (300.0, 350.0, 400.0)))
SPACINGS = tuple(float(s) for s in range(100, 401, 25))


def run_case(preset_name: str, speed: float, spacing: float | None) -> dict[str, Any]:
    """One run (``spacing`` None: one pantograph): each pantograph's statistics."""
    from master.results import summarize
    from models.coupling.monolithic import MonolithicSolver
    from models.presets import load_preset
    changes: dict[str, Any] = {"simulation.speed_kmh": speed, "simulation.duration": None}
    if spacing is not None:
        changes.update({"train.pantographs": 2, "train.spacing": spacing})
    preset = load_preset(preset_name).replace(**changes)
    t0 = time.perf_counter()
    result = MonolithicSolver(preset).run()
    wall = time.perf_counter() - t0
    summary = summarize(result)
    return {"preset": preset_name, "speed_kmh": speed, "spacing_m": spacing, "duration_s": preset.duration,
            "wall_s": wall, "pantographs": [{"offset_m": p["offset_m"], "section_m": p["analysis_section_m"],
                                             "uplift_max_m": p["uplift_at_support_max"], **p["contact_force"]}
                                            for p in summary["pantographs"]]}


def table(rows: list[dict[str, Any]]) -> str:
    out = ["| line | km/h | spacing (m) | pantograph | section (m) | mean (N) | σ (N) | max (N) | min (N) | "
           "loss (%) | uplift (mm) | wall (s) |", "|" + "---|" * 12]
    for r in rows:
        for k, p in enumerate(r["pantographs"]):
            which = "single" if r["spacing_m"] is None else ("leading" if k == 0 else "trailing")
            spacing = "–" if r["spacing_m"] is None else f"{r['spacing_m']:g}"
            uplift = "–" if p["uplift_max_m"] is None else f"{1000 * p['uplift_max_m']:.1f}"
            out.append(f"| {r['preset']} | {r['speed_kmh']:g} | {spacing} | {which} | "
                       f"{p['section_m'][0]:.0f}–{p['section_m'][1]:.0f} | {p['mean']:.1f} | {p['std']:.1f} | "
                       f"{p['max']:.1f} | {p['min']:.1f} | {p['loss_pct']:.2f} | {uplift} | "
                       f"{r['wall_s']:.1f} |")
    return "\n".join(out)


def figure(rows: list[dict[str, Any]], path: Path) -> None:
    """σ and max of each pantograph against spacing, one row of panels per line; leading solid
    with circles, trailing dashed with squares, the single pantograph a dotted level."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(CASES), 2, figsize=(11, 5.0 * len(CASES)), squeeze=False)
    colours = ("tab:blue", "tab:orange", "tab:green")
    for i, (preset, speeds) in enumerate(CASES):
        for j, (key, label) in enumerate((("std", "σ of the 0–20 Hz contact force (N)"),
                                          ("max", "max of the 0–20 Hz contact force (N)"))):
            ax = axes[i][j]
            for colour, speed in zip(colours, speeds):
                mine = [r for r in rows if r["preset"] == preset and r["speed_kmh"] == speed]
                single = [r for r in mine if r["spacing_m"] is None]
                pairs = sorted((r for r in mine if r["spacing_m"] is not None), key=lambda r: r["spacing_m"])
                xs = [r["spacing_m"] for r in pairs]
                ax.plot(xs, [r["pantographs"][0][key] for r in pairs], "-o", color=colour,
                        label=f"{speed:g} km/h leading")
                ax.plot(xs, [r["pantographs"][1][key] for r in pairs], "--s", color=colour,
                        label=f"{speed:g} km/h trailing")
                if single:
                    ax.axhline(single[0]["pantographs"][0][key], color=colour, linestyle=":", linewidth=1.2,
                               label=f"{speed:g} km/h one pantograph")
            ax.set_title(f"{preset}: {'σ' if key == 'std' else 'maximum'}")
            ax.set_xlabel("spacing between the pantographs (m)")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            ax.set_xticks(SPACINGS[::4])
        handles, labels = axes[i][0].get_legend_handles_labels()
        axes[i][0].legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=3,
                          frameon=False)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--figure", type=Path, default=Path("docs") / "multiple.png", help="figure to write")
    ap.add_argument("--workers", type=int, default=2, help="worker processes")
    args = ap.parse_args()
    jobs = [(p, v, s) for p, speeds in CASES for v in speeds for s in (None, *SPACINGS)]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run_case, *zip(*jobs)))
    print(f"`{command_line(module_name(__file__))}`\n\n{machine_line()}\n")
    print(table(rows))
    figure(rows, args.figure)
    write_json(args.json, module_name(__file__), {"rows": rows})


if __name__ == "__main__":
    main()
