"""The stitched catenary against the same catenary without its stitch wires, 250–350 km/h.

    python -m benchmarks.stitched [--json results/stitched.json] > table.md

Runs the monolithic solver on the ``stitched`` preset and on the same line with the stitch wires
taken away (same wires, tensions, spans and droppers: the droppers next to the supports then hang
from the messenger, their lengths found again so the contact wire keeps its design heights), rod
droppers, at each speed, and prints the 0–20 Hz statistics of the contact force over the default
analysis section, the largest uplift at a support, the static elasticity of the contact wire at a
support and at mid-span, and the dropper loads in the section: the droppers within the stitch
wire's half-length of a support (on the stitch wire in the stitched line) and the others. The
tables in docs/stitched.md are this script's output.
"""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from benchmarks.common import command_line, machine_line, module_name, parser, write_json

PRESET = "stitched"
SPEEDS = (250.0, 275.0, 300.0, 325.0, 350.0)
VARIANTS = ("stitched", "simple")


def _preset(variant: str, speed: float) -> Any:
    from models.presets import load_preset
    preset = load_preset(PRESET).replace(**{"simulation.speed_kmh": speed})
    return preset if variant == "stitched" else preset.replace(**{"catenary.stitch_wire": None})


def elasticity(variant: str) -> dict[str, Any]:
    """The static give of the contact wire under 100 N (mm/N) at every station of the middle span,
    from its supports to mid-span."""
    import scipy.sparse.linalg as sla

    from models.catenary.model import CatenaryModel
    model = CatenaryModel(_preset(variant, SPEEDS[0]).catenary)
    line = model.params.line
    start = (line.n_spans // 2) * line.span_length
    solve = sla.factorized(model.K.tocsc())
    out = []
    for x in start + np.linspace(0.0, line.span_length, 27):
        dofs, values = model.load_vector(float(x), 100.0)
        f = np.zeros(model.n_dof)
        f[dofs] = values
        out.append(1000.0 * model.wire_displacement(solve(f), float(x))[0] / 100.0)
    e = np.array(out)
    return {"variant": variant, "x_in_span": list(np.linspace(0.0, line.span_length, 27)), "mm_per_N": list(e),
            "support": float(e[0]), "mid_span": float(e[13]), "max": float(e.max()), "min": float(e.min()),
            "uniformity_pct": float(100.0 * (e.max() - e.min()) / (e.max() + e.min()))}


def run_case(variant: str, speed: float) -> dict[str, Any]:
    from master.results import summarize
    from models.coupling.monolithic import MonolithicSolver
    preset = _preset(variant, speed)
    summary = summarize(MonolithicSolver(preset).run())
    start, end = summary["analysis_section_m"]
    line = preset.catenary.line
    half = 0.5 * (preset.catenary.stitch_wire or _preset("stitched", speed).catenary.stitch_wire).length
    rows: dict[str, Any] = {"variant": variant, "speed_kmh": speed,
                            "uplift_mm": 1000 * summary["uplift_at_support_max"], **summary["contact_force"]}
    for group in ("support", "span"):
        mine = []
        for d in summary["droppers"]:
            x = d["x"]
            in_span = x - (d["span"] - 1) * line.span_length
            near = min(in_span, line.span_length - in_span) < half
            if start <= x <= end and near == (group == "support"):
                mine.append(d)
        rows[f"{group}_droppers"] = len(mine)
        rows[f"{group}_static"] = float(np.mean([d["static_force"] for d in mine]))
        rows[f"{group}_max"] = max(d["max"] for d in mine)
        rows[f"{group}_range"] = max(d["range"] for d in mine)
        rows[f"{group}_slack_s"] = max(d["slack_time"] for d in mine)
    return rows


def table(rows: list[dict[str, Any]]) -> str:
    out = ["| km/h | line | mean (N) | σ (N) | σ/Fm | max (N) | min (N) | loss (%) | uplift (mm) |",
           "|" + "---|" * 9]
    for r in rows:
        out.append(f"| {r['speed_kmh']:g} | {r['variant']} | {r['mean']:.1f} | {r['std']:.1f} | "
                   f"{r['std'] / r['mean']:.2f} | {r['max']:.1f} | {r['min']:.1f} | {r['loss_pct']:.2f} | "
                   f"{r['uplift_mm']:.1f} |")
    return "\n".join(out)


def dropper_table(rows: list[dict[str, Any]]) -> str:
    out = ["| km/h | line | droppers by the supports: static, max, largest range (N), most time slack (s) | "
           "the other droppers: static, max, largest range (N), most time slack (s) |", "|---|---|---|---|"]
    for r in rows:
        cells = [f"{r[f'{g}_static']:.0f}, {r[f'{g}_max']:.0f}, {r[f'{g}_range']:.0f}, {r[f'{g}_slack_s']:.3f}"
                 for g in ("support", "span")]
        out.append(f"| {r['speed_kmh']:g} | {r['variant']} | {cells[0]} | {cells[1]} |")
    return "\n".join(out)


def elasticity_table(rows: list[dict[str, Any]]) -> str:
    out = ["| line | at the support (mm/N) | at mid-span (mm/N) | min – max (mm/N) | non-uniformity (%) |",
           "|---|---|---|---|---|"]
    for e in rows:
        out.append(f"| {e['variant']} | {e['support']:.3f} | {e['mid_span']:.3f} | {e['min']:.3f} – {e['max']:.3f} | "
                   f"{e['uniformity_pct']:.0f} |")
    return "\n".join(out)


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--workers", type=int, default=2, help="worker processes")
    args = ap.parse_args()
    jobs = [(variant, speed) for speed in SPEEDS for variant in VARIANTS]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run_case, *zip(*jobs)))
        static = list(pool.map(elasticity, VARIANTS))
    print(f"`{command_line(module_name(__file__))}`\n\n{machine_line()}\n\n{elasticity_table(static)}\n\n"
          f"{table(rows)}\n\n{dropper_table(rows)}")
    write_json(args.json, module_name(__file__), {"rows": rows, "elasticity": static})


if __name__ == "__main__":
    main()
