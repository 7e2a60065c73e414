"""EN 50318:2002 validation of the reference model.

Acceptance ranges (Annex A, as reproduced by Wang et al., IEEE Transactions, Table III, and public
code reproducing the annex; confidence A in REFERENCE-DATA.md): per speed, each quantity of the
contact force filtered to 0–20 Hz over the analysis section, the maximum uplift at a support and
the contact loss. The reference parameters are never adjusted to land inside these ranges.
"""
from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from master.cosim import Progress
    from master.run import SolverOptions

#: quantity -> (label, unit, {speed km/h: (low, high)}); uplift in mm
RANGES: dict[str, tuple[str, str, dict[int, tuple[float, float]]]] = {
    "mean": ("mean contact force Fm", "N", {250: (110.0, 120.0), 300: (110.0, 120.0)}),
    "std": ("standard deviation σ", "N", {250: (26.0, 31.0), 300: (32.0, 40.0)}),
    "stat_max": ("statistical maximum Fm + 3σ", "N", {250: (190.0, 210.0), 300: (210.0, 230.0)}),
    "stat_min": ("statistical minimum Fm − 3σ", "N", {250: (20.0, 40.0), 300: (-5.0, 20.0)}),
    "max": ("actual maximum", "N", {250: (175.0, 210.0), 300: (190.0, 225.0)}),
    "min": ("actual minimum", "N", {250: (50.0, 75.0), 300: (30.0, 55.0)}),
    "uplift": ("maximum uplift at support", "mm", {250: (48.0, 55.0), 300: (55.0, 65.0)}),
    "loss_pct": ("percentage of contact loss", "%", {250: (0.0, 0.0), 300: (0.0, 0.0)}),
}
SPEEDS = (250, 300)
PRESET = "en50318-2002"


def check(summary: dict[str, Any], speed: int) -> list[dict[str, Any]]:
    """Each quantity of a run's summary beside its range, with pass/fail."""
    cf = summary["contact_force"]
    values = {**cf, "uplift": 1000.0 * summary["uplift_at_support_max"]}
    rows = []
    for key, (label, unit, ranges) in RANGES.items():
        low, high = ranges[speed]
        value = float(values[key])
        rows.append({"quantity": key, "label": label, "unit": unit, "value": value, "low": low, "high": high,
                     "pass": bool(low - 1e-9 <= value <= high + 1e-9)})
    return rows


def format_table(speed: int, rows: list[dict[str, Any]]) -> str:
    lines = [f"EN 50318:2002 reference model at {speed} km/h",
             f"  {'quantity':34s} {'value':>9s}   {'range':>17s}  result"]
    for r in rows:
        rng = f"{r['low']:g} – {r['high']:g} {r['unit']}"
        lines.append(f"  {r['label']:34s} {r['value']:9.2f}   {rng:>17s}  {'pass' if r['pass'] else 'FAIL'}")
    return "\n".join(lines)


@dataclass(frozen=True)
class ValidationOutcome:
    """What :func:`validate` found: per speed the rows of :func:`check`, and the report's path."""

    rows: dict[int, list[dict[str, Any]]]
    report: Path

    @property
    def passed(self) -> bool:
        return all(r["pass"] for rows in self.rows.values() for r in rows)


#: what a validation folder holds: a results folder per speed, the table and the report
_OUT_NAMES = {*(str(v) for v in SPEEDS), "validation.json", "validation.html"}


def check_out(out: Path) -> None:
    """Raise OutputError unless ``out`` is new, empty, or a validation folder written before (whose
    results folders a new validation replaces)."""
    from master.files import OutputError, check_folder_out, check_results_out
    out = Path(out)
    check_folder_out("--out", out)
    if out.is_dir():
        other = {p.name for p in out.iterdir() if not p.name.startswith(".")} - _OUT_NAMES   # hidden: ours
        if other:
            raise OutputError("--out", out, f"holds other files than a validation ({', '.join(sorted(other)[:3])}); "
                                            "choose a new folder")
        for speed in SPEEDS:
            check_results_out(out / str(speed))


def validate(*, options: SolverOptions, out: Path, progress: Progress | None = None,
             show: Callable[[str], None] | None = None) -> ValidationOutcome:
    """Run the reference model at every speed of the standard with ``options``, write a results
    folder and a report per speed, ``validation.json`` and ``validation.html`` into ``out``;
    ``show`` gets each speed's table as text."""
    from master.report import write_report, write_validation_report
    from master.run import run_case
    from models.presets import load_preset
    results: dict[int, dict[str, Any]] = {}
    for speed in SPEEDS:
        preset = load_preset(PRESET).replace(**{"simulation.speed_kmh": float(speed)})
        folder = Path(out) / str(speed)
        _, summary = run_case(preset, options=options, out=folder, progress=progress)
        rows = check(summary, speed)
        write_report(folder, title=f"EN 50318 reference model at {speed} km/h")
        results[speed] = {"rows": rows, "summary": summary}
        if show:
            show(format_table(speed, rows))
    outcome_rows = {speed: item["rows"] for speed, item in results.items()}
    passed = all(r["pass"] for rows in outcome_rows.values() for r in rows)
    (Path(out) / "validation.json").write_text(json.dumps(
        {"standard": "EN 50318:2002", "preset": PRESET, "passed": passed,
         "speeds": {str(k): v for k, v in outcome_rows.items()}}, indent=2) + "\n", encoding="utf-8")
    return ValidationOutcome(outcome_rows, write_validation_report(Path(out), results))
