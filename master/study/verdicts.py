"""The paper's findings beside ours, each with a verdict."""
from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Final, Literal

from master.study.config import MIDDLE, PAPER_CPU, SPAN, StudyConfig
from master.study.results import StudyResults, fmt_pct, maxabs

AGREES: Final = "agrees"
DIFFERS: Final = "DIFFERS"
NOT_TESTED: Final = "not tested"
VerdictName = Literal["agrees", "DIFFERS", "not tested"]
#: how the unfiltered peaks are quoted beside the 0–20 Hz figures the verdicts are based on (converged
#: under the dropper-load setting the study runs with by default)
RAW = "; raw: "
#: the two readings of the paper's "maximum relative difference": the difference of the maximum
#: loads over the run, and the largest pointwise difference during the passage (the suffix of the
#: topic, the DropperStats fields of the 0–20 Hz and of the raw force)
METRICS = (("", "max_vs_rod_pct", "raw_max_vs_rod_pct"),
           (", pointwise", "pointwise_vs_rod_pct", "raw_pointwise_vs_rod_pct"))


@dataclass(frozen=True)
class Verdict:
    """A finding of the paper's (``topic``, what the ``paper`` says), ``ours``, the ``verdict`` and
    the ``criterion`` it was judged by."""

    topic: str
    paper: str
    ours: str
    verdict: VerdictName
    criterion: str

    def to_json(self) -> dict[str, str]:
        return asdict(self)


def _near(ours: float, paper: float) -> bool:
    """Magnitude criterion for a figure the paper quotes: within a factor of two of it."""
    return math.isfinite(ours) and paper / 2.0 <= abs(ours) <= 2.0 * paper


def _speeds(cfg: StudyConfig) -> str:
    return ", ".join(f"{v:g}" for v in cfg.speeds) + " km/h"


def compare_with_paper(cfg: StudyConfig, res: StudyResults) -> list[Verdict]:
    """Each finding of the paper (REFERENCE-DATA.md §4 and the paper's text) beside ours, with a
    verdict — agrees, DIFFERS, or not tested — and the criterion it was judged by.

    A figure the paper quotes agrees when ours is within a factor of two of it; a bound ("within
    X %") when ours keeps to it. A finding is not tested when the configuration lacks what it is
    about (the paper's 250 and 400 km/h for a claim over that range, 350 km/h for its single-speed
    figures, stiffnesses on both sides of 2100 kN/m) or when a number it needs is undefined."""
    rows: list[Verdict] = []
    speeds = cfg.speeds
    v0 = cfg.reference_speed
    whole_range = 250.0 in cfg.speeds and 400.0 in cfg.speeds
    at_350 = 350.0 in cfg.speeds

    def add(topic: str, paper: str, ours: str, agrees: bool, criterion: str, needs: str | None = None,
            numbers: Iterable[float] = ()) -> None:
        if needs is None and not all(math.isfinite(x) for x in numbers):
            needs = "a number it needs is undefined"
        verdict: VerdictName = NOT_TESTED if needs else (AGREES if agrees else DIFFERS)
        rows.append(Verdict(topic, paper, ours, verdict, f"{criterion}; needs {needs}" if needs else criterion))

    range_need = None if whole_range else "250 and 400 km/h"
    ref_need = None if at_350 else "350 km/h"

    worst = maxabs(res.contact_force[v][m].max_abs_diff_pct for v in speeds for m in ("beam", "spring"))
    add("contact force, three models (Fig. 6)", "agree within 1.5 % at 250–400 km/h",
        f"largest difference to rod in mean, σ or max at {_speeds(cfg)}: {worst:.2f} %", worst <= 1.5,
        "bound: ours ≤ 1.5 %", range_need, [worst])

    beam, spring = res.middle_dropper["beam"], res.middle_dropper["spring"]
    b = maxabs([beam.mean_vs_rod_pct, beam.max_vs_rod_pct])
    add("validation dropper, beam vs rod (span 3, middle; Figs. 4–5)",
        "beam and rod both within 3.6 % of the measurement (mean and max load), 350 km/h",
        f"beam vs rod at {v0:g} km/h: mean {fmt_pct(beam.mean_vs_rod_pct)}, max "
        f"{fmt_pct(beam.max_vs_rod_pct)}{RAW}{fmt_pct(beam.raw_max_vs_rod_pct)}",
        b <= 3.6, "bound: ours ≤ 3.6 % (we have no measurement: the rod stands in for it)", ref_need, [b])
    sp = maxabs([spring.mean_vs_rod_pct, spring.max_vs_rod_pct])
    add("validation dropper, spring (span 3, middle; Figs. 4–5)",
        "spring up to 9.2 % from the measurement (mean and max load), 350 km/h",
        f"spring vs rod at {v0:g} km/h: mean {fmt_pct(spring.mean_vs_rod_pct)}, max "
        f"{fmt_pct(spring.max_vs_rod_pct)}{RAW}{fmt_pct(spring.raw_max_vs_rod_pct)}",
        _near(sp, 9.2), "ours within a factor of two of 9.2 % (the rod standing in for the measurement)",
        ref_need, [sp])
    add("validation dropper, spring, pointwise (span 3, middle; Figs. 4–5)",
        "spring up to 9.2 % from the measurement, 350 km/h",
        f"largest pointwise difference to rod during the passage at {v0:g} km/h: "
        f"{fmt_pct(spring.pointwise_vs_rod_pct)}{RAW}{fmt_pct(spring.raw_pointwise_vs_rod_pct)}",
        _near(spring.pointwise_vs_rod_pct, 9.2),
        "ours within a factor of two of 9.2 % (the rod standing in for the measurement)", ref_need,
        [spring.pointwise_vs_rod_pct])

    sd = res.speed_droppers
    d34 = ((SPAN, 3), (SPAN, 4))
    bvr = maxabs(sd[i][v]["beam"].max_vs_rod_pct for i in d34 for v in speeds)
    bvr_raw = maxabs(sd[i][v]["beam"].raw_max_vs_rod_pct for i in d34 for v in speeds)
    add("beam vs rod at droppers 3 and 4 (Figs. 9–10)", "within 2.1 % at 250–400 km/h",
        f"largest difference of the maximum load at {_speeds(cfg)}: {bvr:.2f} %{RAW}{bvr_raw:.1f} %", bvr <= 2.1,
        "bound: ours ≤ 2.1 %", range_need, [bvr])

    for reading, filtered, raw in METRICS:
        svr = {v: maxabs(getattr(sd[i][v]["spring"], filtered) for i in d34) for v in speeds}
        svr_raw = {v: maxabs(getattr(sd[i][v]["spring"], raw) for i in d34) for v in speeds}
        ours = (", ".join(f"{v:g} km/h: {d:.1f} %" for v, d in svr.items())
                + RAW + ", ".join(f"{d:.1f} %" for d in svr_raw.values()))
        lo = svr[250.0] if whole_range else float("nan")
        hi = svr[400.0] if whole_range else float("nan")
        add(f"spring vs rod at droppers 3 and 4{reading} (Fig. 11)", "3.2 % at 250 km/h rising to 9.7 % at 400 km/h",
            ours, hi > lo and _near(lo, 3.2) and _near(hi, 9.7),
            "ours rises from 250 to 400 km/h, within a factor of two of 3.2 % and 9.7 % there", range_need, [lo, hi])

    kid2, kid3 = res.k_id[(SPAN, 2)], res.k_id[(SPAN, 3)]
    below = [k for k in cfg.k_id if 1.1e6 <= k < 2.1e6]
    above = [k for k in cfg.k_id if 2.1e6 < k <= 3.1e6]
    kid_need = ref_need or (None if 2.1e6 in cfg.k_id and below and above
                            else "k_id = 2100 kN/m and values on both sides within 1000 kN/m")
    for reading, filtered, raw in METRICS:
        if 2.1e6 in cfg.k_id:
            d3, raw3 = getattr(kid3[2.1e6], filtered), getattr(kid3[2.1e6], raw)
            near = maxabs(getattr(kid3[k], filtered) for k in [*below, 2.1e6, *above])
            ours = f"{d3:+.1f} % at 2100 kN/m; largest within ±1000 kN/m {near:.1f} %{RAW}{raw3:+.1f} % at 2100 kN/m"
        else:
            d3 = near = float("nan")
            ours = "k_id = 2100 kN/m not run"
        add(f"spring stiffness, dropper 3{reading} (Fig. 8b)", "4.78 % at k_id = 2100 kN/m; below 10 % within "
            "±1000 kN/m", ours, _near(d3, 4.78) and near < 10.0,
            "ours within a factor of two of 4.78 %, and below 10 % within ±1000 kN/m", kid_need, [d3, near])
        if 1.5e6 in cfg.k_id and 3.0e6 in cfg.k_id:
            a, b = getattr(kid2[1.5e6], filtered), getattr(kid2[3.0e6], filtered)
            ours = (f"{a:+.1f} % at 1500 kN/m, {b:+.1f} % at 3000 kN/m{RAW}{getattr(kid2[1.5e6], raw):+.1f} %, "
                    f"{getattr(kid2[3.0e6], raw):+.1f} %")
            need = ref_need
        else:
            a = b = float("nan")
            ours, need = "k_id = 1500 and 3000 kN/m not both run", ref_need or "k_id = 1500 and 3000 kN/m"
        add(f"spring stiffness, dropper 2{reading} (Fig. 8d)", "45 % at 1500 kN/m, 7.2 % at 3000 kN/m", ours,
            _near(a, 45.0) and _near(b, 7.2), "ours within a factor of two of 45 % and of 7.2 %", need, [a, b])

    span = res.span_droppers
    ours = (f"spring vs rod, max load at {v0:g} km/h: "
            + ", ".join(f"d{i} {row['spring'].max_vs_rod_pct:+.1f} %" for (_, i), row in span.items())
            + RAW + ", ".join(f"d{i} {row['spring'].raw_max_vs_rod_pct:+.1f} %" for (_, i), row in span.items()))
    ends = min(abs(span[d]["spring"].max_vs_rod_pct) for d in ((SPAN, 1), (SPAN, len(span))))
    middle = abs(span[(SPAN, MIDDLE)]["spring"].max_vs_rod_pct)
    add("five droppers of span 3 (Fig. 7)", "spring close to rod and beam at dropper 3, far off at droppers 1 and 5",
        ours, ends >= 10.0 and ends >= 2.0 * middle,
        "ours: both end droppers at least 10 % off and twice as far off as the middle one", ref_need, [ends, middle])

    cpu = res.cpu_time_s
    ratio = {v: cpu["beam"][v] / cpu["rod"][v] for v in speeds}
    paper = {v: PAPER_CPU[("beam", v)] / PAPER_CPU[("rod", v)] for v in speeds if ("rod", v) in PAPER_CPU}
    dur = res.setup.duration_s
    ok = bool(paper) and all(_near(ratio[v] - 1.0, paper[v] - 1.0) for v in paper)
    add("CPU time (Table 1)",
        f"rod 1444 s for 8 s at 350 km/h; beam costs {min(paper.values()):.2f}–{max(paper.values()):.2f} times rod"
        if paper else "rod 1444 s for 8 s at 350 km/h; beam 1.75–1.86 times rod",
        f"rod {cpu['rod'][v0]:.1f} s for {dur:g} s at {v0:g} km/h; beam {min(ratio.values()):.2f}–"
        f"{max(ratio.values()):.2f} times rod", ok,
        "ours: beam's extra cost over rod within a factor of two of the paper's at each speed (a different "
        "solver: the absolute times are not compared)", None if paper else "one of 250–400 km/h",
        list(ratio.values()))
    return rows
