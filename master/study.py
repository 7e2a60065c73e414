"""The seed paper's study (sections 3–4), reproduced on the ``seed-350`` line: dropper loads and
contact force of the rod, beam and spring dropper models across speeds, the spring model's
sensitivity to its stiffness k_id, CPU time per model, and the droppers' fatigue spectra.

The cases run as a sweep (:mod:`master.sweep`: Dask, resumable) into ``OUT/runs``; the analysis
writes ``OUT/study.json`` and ``OUT/report.html`` with the figures in ``OUT/figures``.

Definitions (the paper does not state its own):

* dropper loads are compared after the same 0–20 Hz low-pass as the contact force: the raw
  impact peaks after slackening are not converged in mesh or time step (docs/convergence.md), their
  0–20 Hz content is;
* the relative difference of a model to the rod model at a dropper is (X_model − X_rod) / |X_rod|
  of the mean load or of the maximum load over the run; "maximum relative difference" is that of
  the maximum load;
* the contact-force difference between models is the largest relative difference of the mean, σ
  and maximum of the 0–20 Hz force over the analysis section.
"""
from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from master import fatigue
from master.analysis import ResultsFolder, lowpass
from master.sweep import Case, check_out_folder, run_sweep
from models.params import ParameterError

MODELS = ("rod", "beam", "spring")
SPEEDS = (250.0, 300.0, 350.0, 400.0)
K_NAME = "catenary.droppers.spring_stiffness"
#: spring stiffnesses of the k_id study, N/m (the paper's Figure 8 spans about 1000–3000 kN/m)
K_ID = (1.0e6, 1.5e6, 2.1e6, 2.5e6, 3.0e6)
SPAN = 3                     # the paper's measured span; its droppers are numbered 1–5 from the left
MIDDLE = 3                   # the validation dropper: the middle one of span 3
#: droppers passed less than this many spans before the run ends miss part of their free vibration
#: after the passage (their cycles are cut short): position-in-span statistics leave them out
TAIL_SPANS = 2
#: width of the force-range bins of the load spectra, N
SPECTRUM_BIN = 10.0
#: cycles of smaller range are left out of the spectra and the damage (noise), N
MIN_RANGE = 1.0
#: Table 1 of the paper: CPU time (s) of 8 s at each speed, MATLAB ode15s
PAPER_CPU = {("rod", 250.0): 1434.0, ("beam", 250.0): 2533.0, ("rod", 300.0): 1452.0, ("beam", 300.0): 2538.0,
             ("rod", 350.0): 1444.0, ("beam", 350.0): 2545.0, ("rod", 400.0): 1467.0, ("beam", 400.0): 2724.0}


class StudyError(RuntimeError):
    """The study could not be completed (e.g. some cases failed)."""


@dataclass(frozen=True)
class StudyConfig:
    preset: str = "seed-350"
    speeds: tuple[float, ...] = SPEEDS
    k_id: tuple[float, ...] = K_ID
    duration: float | None = None           # None: the preset's
    exponent: float = fatigue.DEFAULT_EXPONENT

    def __post_init__(self) -> None:
        object.__setattr__(self, "speeds", tuple(sorted(set(float(v) for v in self.speeds))))
        object.__setattr__(self, "k_id", tuple(sorted(set(float(k) for k in self.k_id))))
        for name, values in (("speeds", self.speeds), ("k_id", self.k_id)):
            if not values:
                raise ParameterError(name, [], "needs at least one value")
            labels = [f"{v:g}" for v in values]     # the keys of study.json
            if len(set(labels)) != len(labels):
                raise ParameterError(name, list(values), "values must differ in their first six digits")

    def check(self) -> None:
        """Raise ParameterError unless every case is valid and runs far enough for span 3's
        droppers to be passed and to respond (half a span beyond the span's end)."""
        from master.sweep import check_case
        for case in dict.fromkeys(self.cases().values()):
            try:
                preset = case.resolve()
            except ParameterError:
                check_case(case)                   # the same error, naming the case
                raise
            line, sim = preset.catenary.line, preset.simulation
            need = (SPAN + 0.5) * line.span_length
            end = sim.start_position + sim.speed * preset.duration
            if len(line.dropper_positions) < 4:
                raise ParameterError("catenary.line.dropper_positions", list(line.dropper_positions),
                                     "the study needs at least four droppers per span (the paper's line has five)")
            if line.n_spans < SPAN + 1 or sim.start_position >= (SPAN - 1) * line.span_length:
                raise ParameterError("preset", self.preset, f"the study needs the pantograph to run through span {SPAN} "
                                     "and the one after it, from the start of span 1 or 2")
            if end < need:
                raise ParameterError("duration", preset.duration,
                                     f"at {sim.speed_kmh:g} km/h the pantograph stops at {end:.0f} m; the study needs "
                                     f"it to reach {need:.0f} m (half a span past span {SPAN})")
            check_case(case)

    @property
    def reference_speed(self) -> float:
        """The speed of the paper's single-speed figures (350 km/h, or the closest one given)."""
        return min(self.speeds, key=lambda v: abs(v - 350.0))

    def cases(self) -> dict[tuple[str, float, float | None], Case]:
        """(model, speed, k_id or None for the preset's) -> case."""
        common = {} if self.duration is None else {"simulation.duration": self.duration}
        out: dict[tuple[str, float, float | None], Case] = {}
        for model in MODELS:
            for v in self.speeds:
                out[(model, v, None)] = Case.make(self.preset, {**common, "simulation.dropper_model": model,
                                                                "simulation.speed_kmh": float(v)})
        from models.presets import load_preset
        preset_k = load_preset(self.preset).catenary.droppers.spring_stiffness
        for k in self.k_id:
            if preset_k is not None and math.isclose(k, preset_k, rel_tol=1e-12):   # the preset's own value
                out[("spring", self.reference_speed, k)] = out[("spring", self.reference_speed, None)]
                continue
            out[("spring", self.reference_speed, k)] = Case.make(self.preset, {
                **common, "simulation.dropper_model": "spring", "simulation.speed_kmh": self.reference_speed,
                K_NAME: float(k)})
        return out


def rel(a: float, b: float) -> float:
    """Relative difference of ``a`` to ``b``, %."""
    return 100.0 * (a - b) / abs(b) if b != 0 else float("nan")


@dataclass
class Run:
    """One finished case, with its dropper forces filtered to 0–20 Hz."""

    folder: ResultsFolder
    cpu_s: float
    filtered: np.ndarray = field(repr=False)

    @classmethod
    def load(cls, path: Path, cpu_s: float) -> "Run":
        res = ResultsFolder.load(path)
        s = res.series
        dt = float(s["time"][1] - s["time"][0])
        return cls(res, cpu_s, lowpass(s["dropper_force"], dt) if s["dropper_force"].shape[0] > 30
                   else s["dropper_force"].astype(float))

    def column(self, span: int, index: int) -> int:
        s = self.folder.series
        hit = np.flatnonzero((s["dropper_span"] == span) & (s["dropper_index"] == index))
        if not hit.size:
            raise StudyError(f"no dropper {index} in span {span}")
        return int(hit[0])

    def dropper(self, index: int, span: int = SPAN) -> np.ndarray:
        return self.filtered[:, self.column(span, index)]

    def dropper_stats(self, index: int, span: int = SPAN) -> dict[str, float]:
        """Mean, max and min of the 0–20 Hz force, and the raw (unfiltered) maximum."""
        f = self.dropper(index, span)
        raw = self.folder.series["dropper_force"][:, self.column(span, index)]
        return {"mean": float(f.mean()), "max": float(f.max()), "min": float(f.min()), "raw_max": float(raw.max())}

    def versus(self, ref: "Run", index: int, span: int = SPAN) -> dict[str, float]:
        """:meth:`dropper_stats` with the relative differences to the same dropper of ``ref``, %."""
        a, b = self.dropper_stats(index, span), ref.dropper_stats(index, span)
        return {**a, "mean_vs_rod_pct": rel(a["mean"], b["mean"]), "max_vs_rod_pct": rel(a["max"], b["max"]),
                "raw_max_vs_rod_pct": rel(a["raw_max"], b["raw_max"])}

    @property
    def contact(self) -> dict[str, float]:
        return self.folder.summary["contact_force"]


def run_study(cfg: StudyConfig, out: Path, workers: int | None = None, scheduler: str | None = None,
              build_dir: Path | None = None, progress: Callable | None = None) -> tuple[Path, list[dict[str, str]]]:
    """Run (or resume) the study's cases and write its report; returns the report's path and the
    comparison with the paper (the rows of :func:`compare_with_paper`).
    Raises ParameterError, before anything runs, for a configuration that cannot make the study."""
    out = Path(out)
    check_out_folder(out)
    cfg.check()
    cases = cfg.cases()
    unique = list(dict.fromkeys(cases.values()))
    outcome = run_sweep(unique, out / "runs", workers, scheduler, build_dir, progress)
    failed = list(outcome.failed)
    if failed:
        errors = "; ".join(f"{k}: {outcome.table.rows[k].get('error', '')}" for k in failed[:3])
        raise StudyError(f"{len(failed)} of {len(unique)} cases failed ({errors}); "
                         f"see {out / 'runs' / 'summary.csv'}, and run the study again to retry them")
    runs = {}
    for key, case in cases.items():
        row = outcome.table.rows[case.key]
        runs[key] = Run.load(out / "runs" / row["results"], float(row["cpu_s"]))
    results = analyse(cfg, runs)
    (out / "study.json").write_text(json.dumps(_nulls(results), indent=2, default=float, allow_nan=False) + "\n",
                                    encoding="utf-8")
    figs = draw_figures(cfg, runs, results, out / "figures")
    return write_study_report(cfg, results, figs, out), results["comparison"]


# --- analysis ---------------------------------------------------------------------------------------

def analyse(cfg: StudyConfig, runs: dict[tuple[str, float, float | None], Run]) -> dict[str, Any]:
    v0 = cfg.reference_speed
    speeds = list(cfg.speeds)
    base = {(m, v): runs[(m, v, None)] for m in MODELS for v in speeds}
    n_droppers = int(base[("rod", v0)].folder.series["dropper_index"].max())
    out: dict[str, Any] = {"config": {"preset": cfg.preset, "speeds_kmh": speeds, "k_id_N_per_m": list(cfg.k_id),
                                      "reference_speed_kmh": v0, "span": SPAN, "wohler_exponent": cfg.exponent,
                                      "duration_s": base[("rod", v0)].folder.summary["timing"]["simulated_s"],
                                      "span_length_m": base[("rod", v0)].folder.span_length,
                                      "start_position_m": float(base[("rod", v0)].folder.series["position"][0])}}
    # Figures 4-5: the middle dropper of span 3, three models, reference speed
    out["middle_dropper"] = {m: base[(m, v0)].versus(base[("rod", v0)], MIDDLE) for m in MODELS}
    # Figure 6: contact force of the three models at every speed
    contact = {}
    for v in speeds:
        r = base[("rod", v)].contact
        row = {}
        for m in MODELS:
            c = base[(m, v)].contact
            diffs = {q: rel(c[q], r[q]) for q in ("mean", "std", "max")}
            row[m] = {"mean": c["mean"], "std": c["std"], "max": c["max"], "min": c["min"],
                      "loss_pct": c["loss_pct"], "vs_rod_pct": diffs,
                      "max_abs_diff_pct": max(abs(d) for d in diffs.values())}
        contact[str(v)] = row
    out["contact_force"] = contact
    # Figure 7: the five droppers of span 3 at the reference speed
    out["span_droppers"] = {
        str(i): {m: base[(m, v0)].versus(base[("rod", v0)], i) for m in MODELS} for i in range(1, n_droppers + 1)}
    # the rods' own axial stiffness EA/L, to set beside k_id
    from models.catenary.model import CatenaryModel
    first = base[("rod", v0)].folder
    model = CatenaryModel(first.preset.catenary, "rod")
    k_rod = model.dropper_axial_stiffness()
    d = first.preset.catenary.droppers
    out["span_dropper_rods"] = {}
    for i in out["span_droppers"]:
        j = base[("rod", v0)].column(SPAN, int(i))
        length = float(model.shape.dropper_length[j])
        # the dropper's axial mode against its contact-wire clamp, the wires held still: an upper
        # estimate (the wires' own mass lowers it), the scale above which the models can differ
        mass = d.clamp_mass_contact + d.mass_per_length * length / 3.0
        out["span_dropper_rods"][i] = {"length_m": length, "axial_stiffness_N_per_m": float(k_rod[j]),
                                       "axial_frequency_hz": math.sqrt(k_rod[j] / mass) / (2 * math.pi)}
    # Figure 8: the spring model's stiffness at droppers 2 and 3
    kid = {}
    for i in (2, 3):
        kid[str(i)] = {f"{k:g}": runs[("spring", v0, k)].versus(base[("rod", v0)], i) for k in cfg.k_id}
    out["k_id"] = kid
    # Figures 9-11: speed at droppers 3 and 4
    sp = {}
    for i in (3, 4):
        sp[str(i)] = {str(v): {m: base[(m, v)].versus(base[("rod", v)], i) for m in MODELS} for v in speeds}
    out["speed_droppers"] = sp
    # Table 1: CPU time
    out["cpu_time_s"] = {m: {str(v): base[(m, v)].cpu_s for v in speeds} for m in MODELS}
    # fatigue: every dropper inside the analysis section, every model, every speed
    out["fatigue"] = {}
    counted = {}
    for v in speeds:
        for m in MODELS:
            run = base[(m, v)]
            s = run.folder.series
            lo, hi = run.folder.summary["analysis_section_m"]
            inside = np.flatnonzero((s["dropper_x"] >= lo) & (s["dropper_x"] <= hi))
            counted[(m, v)] = [(j, fatigue.cycles(run.filtered[:, j])) for j in inside]
    # one set of range bins for every dropper, model and speed: spectra compare directly
    top = max([float(r.max()) for per in counted.values() for _, (r, _c) in per if r.size] + [SPECTRUM_BIN])
    edges = np.arange(0.0, SPECTRUM_BIN * (math.floor(top / SPECTRUM_BIN) + 2), SPECTRUM_BIN)
    out["fatigue_spectrum_edges_N"] = edges.tolist()
    for v in speeds:
        per_model = {}
        for m in MODELS:
            s = base[(m, v)].folder.series
            per_model[m] = [{"span": int(s["dropper_span"][j]), "index": int(s["dropper_index"][j]),
                             "x": float(s["dropper_x"][j]), **fatigue.summarize(r, c, cfg.exponent, MIN_RANGE),
                             "spectrum": fatigue.spectrum(r[r >= MIN_RANGE], c[r >= MIN_RANGE], edges).tolist()}
                            for j, (r, c) in counted[(m, v)]]
        out["fatigue"][str(v)] = per_model
    # the same by position in the span, averaged over the section's droppers that were passed at
    # least TAIL_SPANS spans before the run ended
    out["fatigue_by_position"] = {}
    for v in speeds:
        run = base[("rod", v)]
        lo = run.folder.summary["analysis_section_m"][0]
        hi = float(run.folder.series["position"][-1]) - TAIL_SPANS * run.folder.span_length
        out["fatigue_by_position"][str(v)] = {
            m: {str(i): _mean_or_nan([d["equivalent_range"] for d in out["fatigue"][str(v)][m]
                                      if d["index"] == i and lo <= d["x"] <= hi])
                for i in range(1, n_droppers + 1)} for m in MODELS}
        out["fatigue_by_position"][str(v)]["from_m"] = lo
        out["fatigue_by_position"][str(v)]["to_m"] = hi
    # whether the start of the run adds to the cycles: the section's first span against the rest
    run = base[("rod", v0)]
    pos = out["fatigue_by_position"][str(v0)]
    lo, hi, L = pos["from_m"], pos["to_m"], run.folder.span_length
    fat = out["fatigue"][str(v0)]["rod"]
    first = [d["equivalent_range"] for d in fat if lo <= d["x"] < min(lo + L, hi)]
    rest = [d["equivalent_range"] for d in fat if lo + L <= d["x"] <= hi]
    out["start_transient"] = {"first_span_from_m": lo, "first_span_equivalent_range_N": _mean_or_nan(first),
                              "rest_equivalent_range_N": _mean_or_nan(rest)}
    out["comparison"] = compare_with_paper(cfg, out)
    return out


#: how the unfiltered peaks are quoted beside the 0–20 Hz figures the verdicts are based on
RAW = "; raw peaks (not converged): "


def _mean_or_nan(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def _fmt_pct(x: float) -> str:
    return f"{x:+.1f} %" if math.isfinite(x) else "n/a"


def _nulls(value: Any) -> Any:
    """``value`` with NaN and infinities as None (null in strict JSON)."""
    if isinstance(value, dict):
        return {k: _nulls(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_nulls(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _maxabs(values) -> float:
    vals = [abs(v) for v in values if math.isfinite(v)]
    return max(vals) if vals else float("nan")


def _near(ours: float, paper: float) -> bool:
    """Magnitude criterion for a figure the paper quotes: within a factor of two of it."""
    return math.isfinite(ours) and paper / 2.0 <= abs(ours) <= 2.0 * paper


NOT_TESTED = "not tested"


def compare_with_paper(cfg: StudyConfig, res: dict[str, Any]) -> list[dict[str, str]]:
    """Each finding of the paper (REFERENCE-DATA.md §4 and the paper's text) beside ours, with a
    verdict — agrees, DIFFERS, or not tested — and the criterion it was judged by.

    A figure the paper quotes agrees when ours is within a factor of two of it; a bound ("within
    X %") when ours keeps to it. A finding is not tested when the configuration lacks what it is
    about (the paper's 250 and 400 km/h for a claim over that range, 350 km/h for its single-speed
    figures, stiffnesses on both sides of 2100 kN/m) or when a number it needs is undefined."""
    rows: list[dict[str, str]] = []
    speeds = [str(v) for v in cfg.speeds]
    v0 = str(cfg.reference_speed)
    whole_range = 250.0 in cfg.speeds and 400.0 in cfg.speeds
    at_350 = 350.0 in cfg.speeds

    def add(topic, paper, ours, agrees, criterion, needs=None, numbers=()):
        if needs is None and not all(math.isfinite(x) for x in numbers):
            needs = "a number it needs is undefined"
        verdict = NOT_TESTED if needs else ("agrees" if agrees else "DIFFERS")
        rows.append({"topic": topic, "paper": paper, "ours": ours, "verdict": verdict,
                     "criterion": f"{criterion}; needs {needs}" if needs else criterion})

    range_need = None if whole_range else "250 and 400 km/h"
    ref_need = None if at_350 else "350 km/h"

    worst = _maxabs(res["contact_force"][v][m]["max_abs_diff_pct"] for v in speeds for m in ("beam", "spring"))
    add("contact force, three models (Fig. 6)", "agree within 1.5 % at 250–400 km/h",
        f"largest difference to rod in mean, σ or max at {_speeds(cfg)}: {worst:.2f} %", worst <= 1.5,
        "bound: ours ≤ 1.5 %", range_need, [worst])

    mid = res["middle_dropper"]
    b = _maxabs([mid["beam"]["mean_vs_rod_pct"], mid["beam"]["max_vs_rod_pct"]])
    add("validation dropper, beam vs rod (span 3, middle; Figs. 4–5)",
        "beam and rod both within 3.6 % of the measurement (mean and max load), 350 km/h",
        f"beam vs rod at {float(v0):g} km/h: mean {_fmt_pct(mid['beam']['mean_vs_rod_pct'])}, max "
        f"{_fmt_pct(mid['beam']['max_vs_rod_pct'])}{RAW}{_fmt_pct(mid['beam']['raw_max_vs_rod_pct'])}",
        b <= 3.6, "bound: ours ≤ 3.6 % (we have no measurement: the rod stands in for it)", ref_need, [b])
    sp = _maxabs([mid["spring"]["mean_vs_rod_pct"], mid["spring"]["max_vs_rod_pct"]])
    add("validation dropper, spring (span 3, middle; Figs. 4–5)",
        "spring up to 9.2 % from the measurement (mean and max load), 350 km/h",
        f"spring vs rod at {float(v0):g} km/h: mean {_fmt_pct(mid['spring']['mean_vs_rod_pct'])}, max "
        f"{_fmt_pct(mid['spring']['max_vs_rod_pct'])}{RAW}{_fmt_pct(mid['spring']['raw_max_vs_rod_pct'])}",
        _near(sp, 9.2), "ours within a factor of two of 9.2 % (the rod standing in for the measurement)",
        ref_need, [sp])

    bvr = _maxabs(res["speed_droppers"][i][v]["beam"]["max_vs_rod_pct"] for i in ("3", "4") for v in speeds)
    bvr_raw = _maxabs(res["speed_droppers"][i][v]["beam"]["raw_max_vs_rod_pct"] for i in ("3", "4") for v in speeds)
    add("beam vs rod at droppers 3 and 4 (Figs. 9–10)", "within 2.1 % at 250–400 km/h",
        f"largest difference of the maximum load at {_speeds(cfg)}: {bvr:.2f} %{RAW}{bvr_raw:.1f} %", bvr <= 2.1,
        "bound: ours ≤ 2.1 %", range_need, [bvr])

    svr = [_maxabs(res["speed_droppers"][i][v]["spring"]["max_vs_rod_pct"] for i in ("3", "4")) for v in speeds]
    svr_raw = [_maxabs(res["speed_droppers"][i][v]["spring"]["raw_max_vs_rod_pct"] for i in ("3", "4"))
               for v in speeds]
    ours = (", ".join(f"{float(v):g} km/h: {d:.1f} %" for v, d in zip(speeds, svr))
            + RAW + ", ".join(f"{d:.1f} %" for d in svr_raw))
    lo = svr[speeds.index("250.0")] if whole_range else float("nan")
    hi = svr[speeds.index("400.0")] if whole_range else float("nan")
    add("spring vs rod at droppers 3 and 4 (Fig. 11)", "3.2 % at 250 km/h rising to 9.7 % at 400 km/h", ours,
        hi > lo and _near(lo, 3.2) and _near(hi, 9.7),
        "ours rises from 250 to 400 km/h, within a factor of two of 3.2 % and 9.7 % there", range_need, [lo, hi])

    kid = res["k_id"]
    below = [k for k in cfg.k_id if 1.1e6 <= k < 2.1e6]
    above = [k for k in cfg.k_id if 2.1e6 < k <= 3.1e6]
    kid_need = ref_need or (None if 2.1e6 in cfg.k_id and below and above
                            else "k_id = 2100 kN/m and values on both sides within 1000 kN/m")
    if 2.1e6 in cfg.k_id:
        d3, raw3 = kid["3"]["2.1e+06"]["max_vs_rod_pct"], kid["3"]["2.1e+06"]["raw_max_vs_rod_pct"]
        near = _maxabs(kid["3"][f"{k:g}"]["max_vs_rod_pct"] for k in [*below, 2.1e6, *above])
        ours = f"{d3:+.1f} % at 2100 kN/m; largest within ±1000 kN/m {near:.1f} %{RAW}{raw3:+.1f} % at 2100 kN/m"
    else:
        d3 = near = float("nan")
        ours = "k_id = 2100 kN/m not run"
    add("spring stiffness, dropper 3 (Fig. 8b)", "4.78 % at k_id = 2100 kN/m; below 10 % within ±1000 kN/m", ours,
        _near(d3, 4.78) and near < 10.0, "ours within a factor of two of 4.78 %, and below 10 % within ±1000 kN/m",
        kid_need, [d3, near])
    if 1.5e6 in cfg.k_id and 3.0e6 in cfg.k_id:
        a, b = kid["2"]["1.5e+06"]["max_vs_rod_pct"], kid["2"]["3e+06"]["max_vs_rod_pct"]
        ours = (f"{a:+.1f} % at 1500 kN/m, {b:+.1f} % at 3000 kN/m{RAW}{kid['2']['1.5e+06']['raw_max_vs_rod_pct']:+.1f} %, "
                f"{kid['2']['3e+06']['raw_max_vs_rod_pct']:+.1f} %")
        need = ref_need
    else:
        a = b = float("nan")
        ours, need = "k_id = 1500 and 3000 kN/m not both run", ref_need or "k_id = 1500 and 3000 kN/m"
    add("spring stiffness, dropper 2 (Fig. 8d)", "45 % at 1500 kN/m, 7.2 % at 3000 kN/m", ours,
        _near(a, 45.0) and _near(b, 7.2), "ours within a factor of two of 45 % and of 7.2 %", need, [a, b])

    sd = res["span_droppers"]
    ours = (f"spring vs rod, max load at {float(v0):g} km/h: "
            + ", ".join(f"d{i} {sd[i]['spring']['max_vs_rod_pct']:+.1f} %" for i in sd)
            + RAW + ", ".join(f"d{i} {sd[i]['spring']['raw_max_vs_rod_pct']:+.1f} %" for i in sd))
    ends = min(abs(sd[i]["spring"]["max_vs_rod_pct"]) for i in ("1", str(len(sd))))
    middle = abs(sd[str(MIDDLE)]["spring"]["max_vs_rod_pct"])
    add("five droppers of span 3 (Fig. 7)", "spring close to rod and beam at dropper 3, far off at droppers 1 and 5",
        ours, ends >= 10.0 and ends >= 2.0 * middle,
        "ours: both end droppers at least 10 % off and twice as far off as the middle one", ref_need, [ends, middle])

    cpu = res["cpu_time_s"]
    ratio = {v: cpu["beam"][v] / cpu["rod"][v] for v in speeds}
    paper = {v: PAPER_CPU[("beam", float(v))] / PAPER_CPU[("rod", float(v))] for v in speeds
             if ("rod", float(v)) in PAPER_CPU}
    dur = res["config"]["duration_s"]
    ok = bool(paper) and all(_near(ratio[v] - 1.0, paper[v] - 1.0) for v in paper)
    add("CPU time (Table 1)",
        f"rod 1444 s for 8 s at 350 km/h; beam costs {min(paper.values()):.2f}–{max(paper.values()):.2f} times rod"
        if paper else "rod 1444 s for 8 s at 350 km/h; beam 1.75–1.86 times rod",
        f"rod {cpu['rod'][v0]:.1f} s for {dur:g} s at {float(v0):g} km/h; beam {min(ratio.values()):.2f}–"
        f"{max(ratio.values()):.2f} times rod", ok,
        "ours: beam's extra cost over rod within a factor of two of the paper's at each speed (a different "
        "solver: the absolute times are not compared)", None if paper else "one of 250–400 km/h",
        list(ratio.values()))
    return rows


def _speeds(cfg: StudyConfig) -> str:
    return ", ".join(f"{v:g}" for v in cfg.speeds) + " km/h"


# --- figures ----------------------------------------------------------------------------------------

COLORS = {"rod": "C0", "beam": "C1", "spring": "C2"}


def _window(run: Run, spans: tuple[int, int] = (SPAN - 1, SPAN + 2)) -> np.ndarray:
    """Samples while the pantograph is within spans ``spans`` (1-based, inclusive start)."""
    L = run.folder.span_length
    x = run.folder.series["position"]
    sel = (x >= (spans[0] - 1) * L) & (x <= spans[1] * L)
    return sel if sel.sum() > 10 else np.ones_like(x, dtype=bool)


def draw_figures(cfg: StudyConfig, runs, res: dict[str, Any], out: Path) -> dict[str, Path]:
    from master.html import pyplot
    plt = pyplot()
    out.mkdir(parents=True, exist_ok=True)
    v0 = cfg.reference_speed
    speeds = list(cfg.speeds)
    base = {(m, v): runs[(m, v, None)] for m in MODELS for v in speeds}
    paths: dict[str, Path] = {}

    def save(fig, name):
        paths[name] = out / f"{name}.png"
        fig.tight_layout()
        fig.savefig(paths[name], dpi=100)
        plt.close(fig)

    def dropper_axes(ax, runs_by_label, index, title):
        for label, run, color in runs_by_label:
            sel = _window(run)
            t = run.folder.series["time"][sel]
            ax.plot(t, run.dropper(index)[sel], lw=1.0, color=color, label=label)
        ax.set(title=title, xlabel="time (s)", ylabel="dropper force 0–20 Hz (N)")
        ax.legend(fontsize=7)

    # Figure 4
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True, sharey=True)
    for ax, m in zip(axes, MODELS):
        run = base[(m, v0)]
        sel = _window(run)
        t = run.folder.series["time"][sel]
        j = run.column(SPAN, MIDDLE)
        ax.plot(t, run.folder.series["dropper_force"][sel, j], lw=0.5, color="0.7", label="raw")
        ax.plot(t, run.filtered[sel, j], lw=1.2, color=COLORS[m], label="0–20 Hz")
        ax.set(title=f"{m} model", ylabel="force (N)")
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Fig. 4: middle dropper of span {SPAN}, {v0:g} km/h")
    save(fig, "fig4_middle_dropper")

    # Figure 5
    mid = res["middle_dropper"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for ax, q in zip(axes, ("mean", "max")):
        vals = [mid[m][q] for m in MODELS]
        bars = ax.bar(MODELS, vals, color=[COLORS[m] for m in MODELS])
        for b, m in zip(bars, MODELS):
            ax.annotate(_fmt_pct(mid[m][f"{q}_vs_rod_pct"]) if m != "rod" else "reference",
                        (b.get_x() + b.get_width() / 2, b.get_height()), ha="center", va="bottom", fontsize=8)
        ax.set(title=f"{q} load (0–20 Hz), vs rod", ylabel="N")
    fig.suptitle(f"Fig. 5: middle dropper of span {SPAN}, {v0:g} km/h")
    save(fig, "fig5_dropper_statistics")

    def speed_grid():
        """One panel per speed, two per row; returns the figure and (panel, speed) pairs."""
        n = len(speeds)
        fig, axes = plt.subplots(math.ceil(n / 2), min(n, 2), figsize=(11, 3.2 * math.ceil(n / 2)), squeeze=False)
        for ax in list(axes.flat)[n:]:
            ax.set_visible(False)
        return fig, list(zip(axes.flat, speeds))

    # Figure 6
    fig, panels = speed_grid()
    for ax, v in panels:
        for m in MODELS:
            s = base[(m, v)].folder.series
            ax.plot(s["position"], lowpass(s["contact_force"], float(s["time"][1] - s["time"][0])),
                    lw=0.9, color=COLORS[m], label=m)
        ax.set(title=f"{v:g} km/h", xlabel="position (m)", ylabel="contact force 0–20 Hz (N)")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 6: contact force of the three dropper models")
    save(fig, "fig6_contact_force")

    # Figure 7
    n_d = len(res["span_droppers"])
    fig, axes = plt.subplots(n_d, 1, figsize=(10, 2.4 * n_d), sharex=True)
    for ax, i in zip(np.atleast_1d(axes), range(1, n_d + 1)):
        dropper_axes(ax, [(m, base[(m, v0)], COLORS[m]) for m in MODELS], i, f"dropper {i}")
    fig.suptitle(f"Fig. 7: the droppers of span {SPAN}, {v0:g} km/h")
    save(fig, "fig7_span_droppers")

    # Figure 8
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    cmap = plt.get_cmap("viridis")
    for row, i in enumerate((3, 2)):
        items = [("rod", base[("rod", v0)], "k")] + [
            (f"spring {k / 1e3:g} kN/m", runs[("spring", v0, k)], cmap(q / max(1, len(cfg.k_id) - 1)))
            for q, k in enumerate(cfg.k_id)]
        dropper_axes(axes[row, 0], items, i, f"dropper {i}: time histories")
        d = [res["k_id"][str(i)][f"{k:g}"]["max_vs_rod_pct"] for k in cfg.k_id]
        axes[row, 1].plot([k / 1e3 for k in cfg.k_id], d, "o-", color="C2")
        axes[row, 1].axhline(0, color="0.6", lw=0.8)
        axes[row, 1].set(title=f"dropper {i}: max load, spring vs rod", xlabel="k_id (kN/m)",
                         ylabel="relative difference (%)")
    fig.suptitle(f"Fig. 8: spring stiffness k_id, {v0:g} km/h")
    save(fig, "fig8_spring_stiffness")

    # Figures 9 and 10
    for fig_no, i in ((9, 3), (10, 4)):
        fig, panels = speed_grid()
        for ax, v in panels:
            dropper_axes(ax, [(m, base[(m, v)], COLORS[m]) for m in MODELS], i, f"{v:g} km/h")
        fig.suptitle(f"Fig. {fig_no}: dropper {i} of span {SPAN} at each speed")
        save(fig, f"fig{fig_no}_dropper{i}_speeds")

    # Figure 11
    fig, ax = plt.subplots(figsize=(8, 4))
    for i, ls in (("3", "-"), ("4", "--")):
        for m in ("spring", "beam"):
            ax.plot(speeds, [res["speed_droppers"][i][str(v)][m]["max_vs_rod_pct"] for v in speeds], ls, marker="o",
                    color=COLORS[m], label=f"{m} vs rod, dropper {i}")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set(title="Fig. 11: maximum load, relative difference to rod", xlabel="speed (km/h)", ylabel="%")
    ax.legend(fontsize=8)
    save(fig, "fig11_speed_differences")

    # fatigue: spectra of span 3 at the reference speed, equivalent range along the line
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for m in MODELS:
        run = base[(m, v0)]
        for i, ls in ((1, ":"), (MIDDLE, "-")):
            r, c = fatigue.cycles(run.dropper(i))
            keep = r >= MIN_RANGE
            rr, cc = fatigue.exceedance(r[keep], c[keep])
            if rr.size:
                axes[0].step(cc, rr, where="post", ls=ls, color=COLORS[m], label=f"{m}, dropper {i}")
        fat = res["fatigue"][str(v0)][m]
        axes[1].plot([d["x"] for d in fat], [d["equivalent_range"] for d in fat], ".-", color=COLORS[m], label=m, lw=0.8)
    axes[0].set(xscale="log", title=f"Load spectra, span {SPAN} ({v0:g} km/h)", xlabel="cycles ≥ range",
                ylabel="force range (N)")
    axes[0].legend(fontsize=7)
    axes[1].set(title=f"Damage-equivalent range per dropper (m = {cfg.exponent:g})", xlabel="dropper position (m)",
                ylabel="ΔF_eq (N)")
    axes[1].legend(fontsize=7)
    save(fig, "fatigue")

    n_d = len(res["span_droppers"])
    edges = np.asarray(res["fatigue_spectrum_edges_N"])
    fig, axes = plt.subplots(1, n_d, figsize=(2.3 * n_d + 1, 3.4), sharey=True, squeeze=False)
    for ax, i in zip(axes[0], range(1, n_d + 1)):
        for m in MODELS:
            rows = [d for d in res["fatigue"][str(v0)][m] if d["span"] == SPAN and d["index"] == i]
            if rows:
                ax.stairs(rows[0]["spectrum"], edges, color=COLORS[m], label=m)
        ax.set(title=f"dropper {i}", xlabel="range (N)", yscale="log")
    axes[0, 0].set_ylabel("cycles")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Load spectra, span {SPAN}, {v0:g} km/h (0–20 Hz force)")
    save(fig, "fatigue_spectra")
    return paths


# --- report ------------------------------------------------------------------------------------------

def write_study_report(cfg: StudyConfig, res: dict[str, Any], figs: dict[str, Path], out: Path) -> Path:
    from master.html import STYLE
    from master.html import table as _table
    v0 = cfg.reference_speed
    speeds = [str(v) for v in cfg.speeds]
    rel_img = {k: p.relative_to(out).as_posix() for k, p in figs.items()}
    img = lambda k, alt: f"<img src='{rel_img[k]}' alt='{html.escape(alt)}'>"  # noqa: E731
    comp = res["comparison"]
    differs = [r for r in comp if r["verdict"] == "DIFFERS"]
    untested = [r for r in comp if r["verdict"] == NOT_TESTED]
    cmp_rows = "".join(
        f"<tr><td style='text-align:left'>{html.escape(r['topic'])}</td><td style='text-align:left'>{html.escape(r['paper'])}</td>"
        f"<td style='text-align:left'>{html.escape(r['ours'])}</td>"
        f"<td class='{'pass' if r['verdict'] == 'agrees' else 'fail' if r['verdict'] == 'DIFFERS' else ''}'>{r['verdict']}</td>"
        f"<td style='text-align:left'>{html.escape(r['criterion'])}</td></tr>" for r in comp)
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>Dropper model study</title>{STYLE}</head><body>",
             "<h1>Dropper models: the seed paper's study, reproduced</h1>",
             f"<p>Preset <b>{html.escape(cfg.preset)}</b>, {res['config']['duration_s']:g} s simulated per case, speeds "
             f"{', '.join(f'{float(v):g}' for v in speeds)} km/h, spring stiffness k_id "
             f"{', '.join(f'{k / 1e3:g}' for k in cfg.k_id)} kN/m at {v0:g} km/h. Dropper loads are compared after a "
             "0–20 Hz low-pass; relative differences are to the rod model, of the mean or of the maximum load over the run. "
             "The paper compares with measurements we do not have; where it does, we compare with our rod model.</p>",
             "<h2>Our findings beside the paper's</h2>",
             (f"<p class='fail'>{len(differs)} of {len(comp)} findings differ from the paper's: "
              + "; ".join(html.escape(r["topic"]) for r in differs) + ".</p>") if differs
             else "<p class='pass'>No finding differs from the paper's.</p>",
             (f"<p>{len(untested)} not tested in this configuration: "
              + "; ".join(html.escape(r["topic"]) for r in untested) + ".</p>") if untested else "",
             f"<p>Like the paper's, these comparisons are made at span {SPAN}, "
             f"{(SPAN - 1) * res['config']['span_length_m']:.0f}–{SPAN * res['config']['span_length_m']:.0f} m along the "
             f"line; the pantograph starts at {res['config']['start_position_m']:g} m (the fatigue section measures "
             "what the start of the run adds).</p>",
             "<table><tr><th>finding</th><th>paper</th><th>ours</th><th>verdict</th><th>criterion</th></tr>"
             f"{cmp_rows}</table>", _why_paragraph(res),
             "<h2>Validation dropper (Figs. 4–5)</h2>", img("fig4_middle_dropper", "fig 4"),
             img("fig5_dropper_statistics", "fig 5"),
             _table(["model", "mean (N)", "max (N)", "min (N)", "mean vs rod (%)", "max vs rod (%)", "raw max (N)",
                     "raw max vs rod (%)"],
                    [[m, d["mean"], d["max"], d["min"], d["mean_vs_rod_pct"], d["max_vs_rod_pct"], d["raw_max"],
                      d["raw_max_vs_rod_pct"]] for m, d in res["middle_dropper"].items()]),
             "<h2>Contact force (Fig. 6)</h2>", img("fig6_contact_force", "fig 6"),
             _table(["speed (km/h)", "model", "mean (N)", "σ (N)", "max (N)", "min (N)", "loss (%)",
                     "mean vs rod (%)", "σ vs rod (%)", "max vs rod (%)"],
                    [[float(v), m, d["mean"], d["std"], d["max"], d["min"], d["loss_pct"], d["vs_rod_pct"]["mean"],
                      d["vs_rod_pct"]["std"], d["vs_rod_pct"]["max"]]
                     for v in speeds for m, d in res["contact_force"][v].items()]),
             f"<h2>The droppers of span {SPAN} (Fig. 7)</h2>", img("fig7_span_droppers", "fig 7"),
             _table(["dropper", "model", "mean (N)", "max (N)", "min (N)", "mean vs rod (%)", "max vs rod (%)",
                     "raw max (N)", "raw max vs rod (%)"],
                    [[int(i), m, d["mean"], d["max"], d["min"], d["mean_vs_rod_pct"], d["max_vs_rod_pct"], d["raw_max"],
                      d["raw_max_vs_rod_pct"]] for i, row in res["span_droppers"].items() for m, d in row.items()]),
             "<p>The rods' own axial stiffness EA/L, beside the spring model's k_id:</p>",
             _table(["dropper", "length (m)", "rod EA/L (kN/m)"],
                    [[int(i), d["length_m"], d["axial_stiffness_N_per_m"] / 1e3] for i, d in res["span_dropper_rods"].items()]),
             "<h2>Spring stiffness k_id (Fig. 8)</h2>", _kid_paragraph(res), img("fig8_spring_stiffness", "fig 8"),
             _table(["dropper", "k_id (kN/m)", "max (N)", "max vs rod (%)", "raw max (N)", "raw max vs rod (%)"],
                    [[int(i), float(k) / 1e3, d["max"], d["max_vs_rod_pct"], d["raw_max"], d["raw_max_vs_rod_pct"]]
                     for i, row in res["k_id"].items() for k, d in row.items()]),
             "<h2>Speed (Figs. 9–11)</h2>", img("fig9_dropper3_speeds", "fig 9"), img("fig10_dropper4_speeds", "fig 10"),
             img("fig11_speed_differences", "fig 11"),
             _table(["dropper", "speed (km/h)", "model", "max (N)", "max vs rod (%)", "raw max (N)", "raw max vs rod (%)"],
                    [[int(i), float(v), m, d["max"], d["max_vs_rod_pct"], d["raw_max"], d["raw_max_vs_rod_pct"]]
                     for i, per_v in res["speed_droppers"].items() for v, row in per_v.items() for m, d in row.items()]),
             "<h2>CPU time (Table 1)</h2>",
             "<p>Ours: CPU time of the simulation (model build, static start and FMU co-simulation, not writing "
             "the results), in the worker thread that ran it; cases run side by side, one per worker. The paper's: "
             "MATLAB ode15s, 8 s simulated.</p>",
             _table(["speed (km/h)", "rod, ours (s)", "beam, ours (s)", "spring, ours (s)", "beam/rod, ours",
                     "rod, paper (s)", "beam, paper (s)", "beam/rod, paper"],
                    [[float(v), res["cpu_time_s"]["rod"][v], res["cpu_time_s"]["beam"][v], res["cpu_time_s"]["spring"][v],
                      res["cpu_time_s"]["beam"][v] / res["cpu_time_s"]["rod"][v],
                      PAPER_CPU.get(("rod", float(v)), float("nan")), PAPER_CPU.get(("beam", float(v)), float("nan")),
                      PAPER_CPU.get(("beam", float(v)), float("nan")) / PAPER_CPU.get(("rod", float(v)), float("nan"))]
                     for v in speeds]),
             "<h2>Dropper fatigue</h2>",
             f"<p>Rainflow cycles (ASTM E1049-85) of every dropper's 0–20 Hz force inside the analysis section; "
             f"damage index D = Σ n·ΔF<sup>m</sup> with an assumed S–N exponent m = {cfg.exponent:g}, damage-equivalent "
             "range ΔF_eq = D<sup>1/m</sup> (one pantograph passage). The droppers with the most damaging cycles:</p>",
             img("fatigue", "fatigue"), _fatigue_table(res, speeds, _table),
             _transient_paragraph(res),
             _fatigue_by_position_table(res, speeds, _table) if _has_position_data(res) else "",
             f"<p>Load spectra (cycles per {SPECTRUM_BIN:g} N range bin) of the droppers of span {SPAN} at {v0:g} km/h; "
             "the spectrum of every dropper in the analysis section, each model and speed, is in study.json "
             "(<code>fatigue</code>, bins <code>fatigue_spectrum_edges_N</code>):</p>",
             img("fatigue_spectra", "load spectra"),
             "</body></html>"]
    path = out / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


def _transient_paragraph(res: dict[str, Any]) -> str:
    st = res["start_transient"]
    v0 = res["config"]["reference_speed_kmh"]
    pos = res["fatigue_by_position"][str(v0)]
    if not math.isfinite(st["rest_equivalent_range_N"]) or not math.isfinite(st["first_span_equivalent_range_N"]):
        return (f"<p>The runs are too short for averages by position in the span (droppers passed at least "
                f"{TAIL_SPANS} spans before the end of the run, beyond the section's first span).</p>")
    ratio = st["first_span_equivalent_range_N"] / st["rest_equivalent_range_N"]
    return (f"<p>At {v0:g} km/h (rod), the droppers of the section's first span (from {st['first_span_from_m']:.0f} m, "
            f"nearest the start of the run) have a mean ΔF_eq of {st['first_span_equivalent_range_N']:.0f} N, against "
            f"{st['rest_equivalent_range_N']:.0f} N further on ({ratio:.2f} times): "
            + ("the start of the run adds a transient there. " if ratio > 1.1 else
               "the start of the run adds little. " if ratio > 0.9 else "those droppers see smaller cycles. ")
            + f"Droppers passed within {TAIL_SPANS} spans of the end of the run miss part of their free vibration "
            f"(right-hand figure). By position in the span, averaged over {pos['from_m']:.0f}–{pos['to_m']:.0f} m:</p>")


def _why_paragraph(res: dict[str, Any]) -> str:
    """What separates the models in our results, worded from this study's numbers."""
    filt, raw = [], []
    rows = [row for per_v in res["speed_droppers"].values() for row in per_v.values()]
    rows += list(res["span_droppers"].values())
    for row in rows:
        for m in ("beam", "spring"):
            filt.append(abs(row[m]["max_vs_rod_pct"]))
            raw.append(abs(row[m]["raw_max_vs_rod_pct"]))
    f_max, r_max = _maxabs(filt), _maxabs(raw)
    freq = min(d["axial_frequency_hz"] for d in res["span_dropper_rods"].values())
    same = f_max <= 3.0
    text = (f"<p><b>Reading the verdicts.</b> In the 0–20 Hz band the three dropper models give dropper loads within "
            f"{f_max:.1f} % of each other's maximum at every dropper and speed compared"
            + ("" if not same else ": below 20 Hz every model acts as the same tension-only link")
            + f". The dropper's axial mode against its contact-wire clamp is near {freq:.0f} Hz for the rods of span {SPAN}"
            + (" (an upper estimate), far above 20 Hz" if freq > 100.0 else " (an upper estimate)") + ". "
            f"In the raw impact peaks after a dropper slackens the models differ by up to {r_max:.0f} %; in our model "
            "those peaks change with the mesh and the time step (docs/convergence.md), so no verdict rests on them. ")
    if same and r_max > 3 * max(f_max, 1.0):
        text += "The paper's larger differences may be of that raw kind. "
    return text + ("The paper's own line parameters, spring damping and output filtering are not given, which also "
                   "limits a one-to-one comparison.</p>")


def _kid_paragraph(res: dict[str, Any]) -> str:
    rods = [d["axial_stiffness_N_per_m"] for d in res["span_dropper_rods"].values()]
    parts = []
    for i, row in res["k_id"].items():
        filt = [abs(d["max_vs_rod_pct"]) for d in row.values()]
        raw = [abs(d["raw_max_vs_rod_pct"]) for d in row.values()]
        parts.append(f"dropper {i}: 0–20 Hz maximum load within {max(filt):.1f} % of the rod's for every k_id run, "
                     f"raw peaks within {max(raw):.0f} %")
    ks = [float(k) for k in next(iter(res["k_id"].values()))]
    return (f"<p>k_id from {min(ks) / 1e3:g} to {max(ks) / 1e3:g} kN/m: {'; '.join(parts)}. For scale, the rods of span "
            f"{SPAN} have an axial stiffness EA/L of {min(rods) / 1e3:.0f}–{max(rods) / 1e3:.0f} kN/m.</p>")


def _has_position_data(res: dict[str, Any]) -> bool:
    return any(math.isfinite(x) for per in res["fatigue_by_position"].values() for m in MODELS
               for x in per[m].values())


def _fatigue_by_position_table(res: dict[str, Any], speeds: list[str], table) -> str:
    rows = []
    for v in speeds:
        per = res["fatigue_by_position"][v]
        for m in MODELS:
            rows.append([float(v), m, *[per[m][i] for i in sorted(per[m], key=int)]])
    n = len(res["fatigue_by_position"][speeds[0]]["rod"])
    return table(["speed (km/h)", "model", *[f"dropper {i} ΔF_eq (N)" for i in range(1, n + 1)]], rows)


def _fatigue_table(res: dict[str, Any], speeds: list[str], table) -> str:
    rows = []
    for v in speeds:
        for m, fat in res["fatigue"][v].items():
            top = sorted(fat, key=lambda d: d["damage"], reverse=True)[:3]
            rows.append([float(v), m, *[f"span {d['span']} d{d['index']}: ΔF_eq {d['equivalent_range']:.0f} N, "
                                        f"{d['cycles']:.0f} cycles" for d in top]])
    return table(["speed (km/h)", "model", "most damaged", "second", "third"], rows)
