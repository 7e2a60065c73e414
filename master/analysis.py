"""Statistics of a run, from its arrays or its results folder.

Contact force: low-pass filtered to 0–20 Hz (Butterworth, order 4, zero phase) before statistics;
mean, σ, Fm ± 3σ, actual max and min over an *analysis section*; contact loss as the percentage of
samples without contact in the unfiltered force there (EN 50318's quantity), and an NQ-like proxy:
the contact-loss intervals of the unfiltered force (consecutive samples with F ≤ 0) of at least
:data:`ARC_MIN_DURATION` summed, in % of the running time over the section (NQ itself is measured
arcing, EN 50317: arcs of at least 5 ms). Default section: the line without two
spans at each end (one span on lines of fewer than six spans), where the pinned wire ends disturb
the result, cut to the part the pantograph travelled; on lines of six spans or more it also begins
:data:`RUN_IN_SPANS` spans after the pantograph's start, past the start-up transient, when a
span at least is left after them (else a warning says the section holds the transient) (the
pantograph starts in static equilibrium at full speed: on ``seed-350`` the 0–20 Hz σ per span is
40–48 N in spans 1–3 against 33–41 N from span 4 on). Uplift at a support: the largest rise of the contact wire at the
registration point above its static position. Droppers: static force, mean, max, min and range of
the dynamic force, and the time spent slack, over the whole run.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from master.filters import butter_lowpass, sosfiltfilt
from models.params import ParameterError

if TYPE_CHECKING:
    from models.presets import Preset

CUTOFF_HZ = 20.0
FILTER_ORDER = 4
#: the shortest contact-loss interval the NQ-like proxy counts, s: EN 50317's shortest arc (5 ms)
ARC_MIN_DURATION = 0.005
#: a dropper counts as slack while its force is below this fraction of its static force
SLACK_FRACTION = 1e-6


def lowpass(signal: np.ndarray, sample_time: float, cutoff: float = CUTOFF_HZ) -> np.ndarray:
    """Zero-phase Butterworth low-pass (order 4, applied forward and backward) of a uniformly
    sampled signal, along its first axis (time × channels for several); ``sample_time`` in s,
    ``cutoff`` in Hz."""
    fs = 1.0 / sample_time
    if cutoff >= 0.5 * fs:
        raise ValueError(f"cutoff {cutoff} Hz is not below the Nyquist frequency {0.5 * fs} Hz")
    sos = butter_lowpass(FILTER_ORDER, cutoff, fs)
    return sosfiltfilt(sos, signal, axis=0)


#: spans after the pantograph's start that the default section leaves out (lines of six spans or more)
RUN_IN_SPANS = 3


Supports = np.ndarray
"""Every support's position along a line described span by span (m, the ends included); None for
a line of equal spans, whose supports are at multiples of ``span_length``."""


def _section(span_length: float, n_spans: int, start: float, end: float,
             supports: Supports | None = None) -> tuple[float, float, bool]:
    """The default section's bounds (m, unchecked) and whether it leaves out the run-in: on a line
    of six spans or more, when a span at least is left after it."""
    long_line = n_spans >= 6
    m = 2 if long_line else 1
    if supports is None:
        margin = m * span_length
        high = min(end, n_spans * span_length - margin)
        low = max(start, margin)
        run_length, a_span = RUN_IN_SPANS * span_length, span_length
    else:                                  # spans of their own lengths: the margins at the supports
        high = min(end, float(supports[-1 - m]))
        low = max(start, float(supports[m]))
        first = int(np.clip(np.searchsorted(supports, start, side="right") - 1, 0, n_spans - 1))
        run_length = float(supports[min(first + RUN_IN_SPANS, n_spans)] - supports[first])
        a_span = float(supports[-1] / n_spans)
    run_in = long_line and high - (start + run_length) >= a_span
    if run_in:
        low = max(low, start + run_length)
    return low, high, run_in


def default_section(span_length: float, n_spans: int, start: float, end: float,
                    supports: Supports | None = None) -> tuple[float, float]:
    """The default analysis section (see the module docstring), m."""
    low, high, _ = _section(span_length, n_spans, start, end, supports)
    if high <= low:
        raise ParameterError("section", (start, end), f"no analysis section left between {low:.1f} m and "
                             f"{high:.1f} m (the run is too short, or the line too short, for the default)")
    return low, high


def run_warnings(preset: Preset, section: tuple[float, float] | None = None) -> list[str]:
    """What is legal but unusual in a run of ``preset`` (printed before it, kept in summary.json):
    the preset's own warnings, and a default section too short to leave out the start-up run-in."""
    out = preset.warnings()
    line, sim = preset.catenary.line, preset.simulation
    for k, offset in enumerate(preset.offsets):
        first = sim.start_position - offset
        start, end = max(first, 0.0), first + sim.speed * preset.duration
        which = "the pantograph" if k == 0 else f"pantograph {k + 1}"
        if section is None and line.n_spans >= 6 and not _section(line.span_length, line.n_spans, start, end,
                                                                  line_supports(line))[2]:
            out.append(f"the run is too short to leave out {which}'s start-up transient ({RUN_IN_SPANS} spans after "
                       f"the start at {start:g} m): its analysis section begins where it starts")
    return out


def loss_intervals(lost: np.ndarray) -> list[tuple[int, int]]:
    """The runs of True in the boolean array ``lost``: (first index, number of samples) each."""
    edges = np.diff(np.concatenate(([0], lost.astype(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(int(a), int(b - a)) for a, b in zip(starts, stops)]


def nq_proxy_pct(force: np.ndarray, sample_time: float, min_duration: float = ARC_MIN_DURATION) -> float:
    """The NQ-like proxy of the raw contact force ``force`` (uniformly sampled every ``sample_time``
    s): the contact-loss intervals (consecutive samples with F ≤ 0) lasting ``min_duration`` s or
    more, summed and divided by the running time ``force.size · sample_time``, in %. An interval
    of n samples lasts n·``sample_time``."""
    if force.size == 0:
        return 0.0
    shortest = min_duration - 1e-6 * sample_time      # n·dt in floating point
    lost = sum(n for _, n in loss_intervals(force <= 0.0) if n * sample_time >= shortest)
    return float(100.0 * lost / force.size)


def contact_statistics(time: np.ndarray, position: np.ndarray, force: np.ndarray,
                       section: tuple[float, float], filtered: np.ndarray | None = None) -> dict[str, float]:
    """Statistics of the 0–20 Hz contact force within ``section`` (m) (see the module docstring);
    ``filtered`` is the force already passed through :func:`lowpass`, when the caller has it."""
    if filtered is None:
        filtered = lowpass(force, float(time[1] - time[0]))
    sel = (position >= section[0]) & (position <= section[1])
    if not sel.any():
        raise ParameterError("section", section, "the pantograph never runs within the analysis section")
    f = filtered[sel]
    mean, std = float(f.mean()), float(f.std())
    return {"mean": mean, "std": std, "stat_max": mean + 3 * std, "stat_min": mean - 3 * std,
            "max": float(f.max()), "min": float(f.min()),
            "loss_pct": float(100.0 * np.mean(force[sel] <= 0.0)),
            "nq_proxy_pct": nq_proxy_pct(force[sel], float(time[1] - time[0]))}


def span_statistics(time, position, force, span_length: float, n_spans: int,
                    filtered: np.ndarray | None = None, supports: Supports | None = None) -> list[dict[str, Any]]:
    """Mean, σ, max and min of the 0–20 Hz contact force in every span the pantograph crossed whole."""
    if filtered is None:
        filtered = lowpass(force, float(time[1] - time[0]))
    out = []
    for s in range(n_spans):
        if supports is None:
            lo, hi = s * span_length, (s + 1) * span_length
        else:
            lo, hi = float(supports[s]), float(supports[s + 1])
        if position[0] > lo or position[-1] < hi:
            continue
        f = filtered[(position >= lo) & (position < hi)]
        out.append({"span": s + 1, "mean": float(f.mean()), "std": float(f.std()),
                    "max": float(f.max()), "min": float(f.min())})
    return out


#: how long after a dropper re-tensions its impact is looked for, s: several periods of its axial
#: mode (about 300 Hz), well short of the next passage's loading
RETENSION_WINDOW = 0.01


def retension_peaks(force: np.ndarray, slack: np.ndarray, dt: float) -> list[float]:
    """The largest force within :data:`RETENSION_WINDOW` after each end of a slack interval (or
    until the next slack begins), N: the re-tensioning impact, one per slack interval that ends."""
    ends = np.flatnonzero(slack[:-1] & ~slack[1:]) + 1
    starts = np.flatnonzero(~slack[:-1] & slack[1:]) + 1
    width = max(1, int(round(RETENSION_WINDOW / dt)))
    peaks = []
    for k in ends:
        later = starts[starts > k]
        stop = min(k + width, int(later[0]) if later.size else force.size)
        peaks.append(float(force[k:stop].max()))
    return peaks


def dropper_statistics(time: np.ndarray, forces: np.ndarray, static: np.ndarray) -> list[dict[str, Any]]:
    """Per dropper (columns of ``forces``, the raw force): static force, mean, max, min, range,
    slack time (s), the number of slack intervals, and the re-tensioning impacts (the peak force
    after each slack interval, N) with their largest."""
    dt = float(time[1] - time[0])
    slack = forces <= SLACK_FRACTION * static[None, :]
    out = []
    for j in range(forces.shape[1]):
        peaks = retension_peaks(forces[:, j], slack[:, j], dt)
        intervals = int(np.count_nonzero(slack[1:, j] & ~slack[:-1, j])) + int(slack[0, j])
        out.append({"static_force": float(static[j]), "mean": float(forces[:, j].mean()),
                    "max": float(forces[:, j].max()), "min": float(forces[:, j].min()),
                    "range": float(forces[:, j].max() - forces[:, j].min()),
                    "slack_time": float(slack[:, j].sum() * dt), "slack_intervals": intervals,
                    "retension_peak_max": max(peaks) if peaks else None, "retension_peaks": peaks})
    return out


def support_uplift(support_x: np.ndarray, uplift: np.ndarray, section: tuple[float, float]
                   ) -> tuple[list[dict[str, Any]], float]:
    """Per registration point its largest uplift (m), and the largest within ``section``."""
    per_support: list[dict[str, Any]] = [{"x": float(x), "uplift_max": float(uplift[:, i].max())}
                                         for i, x in enumerate(support_x)]
    inside = (support_x >= section[0]) & (support_x <= section[1])
    return per_support, float(uplift[:, inside].max()) if inside.any() else float("nan")


def passage_uplift(support_x: np.ndarray, uplift: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Per pantograph and registration point (shape (p, ns)) the largest uplift (m) during that
    pantograph's passage: while it is the pantograph nearest the support (``positions``: (nt, p),
    one column per pantograph; with one pantograph, the whole run). NaN where it never is."""
    out = np.full((positions.shape[1], support_x.size), np.nan)
    for i, x in enumerate(support_x):
        nearest = np.argmin(np.abs(positions - x), axis=1)
        for k in range(positions.shape[1]):
            mine = nearest == k
            if mine.any():
                out[k, i] = float(uplift[mine, i].max())
    return out


def pantograph_blocks(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """The per-pantograph blocks of a summary (one of a results folder written before them: its
    one pantograph, from the top-level blocks)."""
    return summary.get("pantographs") or [{"index": 1, "offset_m": 0.0, "contact_force": summary["contact_force"],
                                           "analysis_section_m": summary["analysis_section_m"],
                                           "uplift_at_support_max": summary["uplift_at_support_max"]}]


def line_start(position: np.ndarray) -> float:
    """Where a pantograph's run over the line starts: its first position, or the line's start for
    one that enters the line during the run (it starts up there as a leading one does)."""
    return max(float(position[0]), 0.0)


def _finite_or_none(value: float) -> float | None:
    return None if not np.isfinite(value) else float(value)


def line_supports(line: Any) -> Supports | None:
    """The support positions to give the analysis for ``line`` (a LineGeometry): None for equal spans."""
    return None if not line.span_lengths else line.support_positions()


def pantograph_statistics(series: dict[str, np.ndarray], span_length: float, n_spans: int,
                          section: tuple[float, float] | None = None, supports: Supports | None = None,
                          passages: np.ndarray | None = None) -> list[dict[str, Any]]:
    """One block per pantograph (leading first): its offset behind the leading one, its analysis
    section (the default one of its own run over the line, unless ``section`` is given), the 0–20 Hz
    statistics of its contact force there, the largest uplift at a support of the section during its
    passage (while it is the pantograph nearest the support; ``passages``: :func:`passage_uplift`
    when the caller has it), and its per-span statistics."""
    t = series["time"]
    positions = series.get("positions", series["position"][:, None])
    forces = series.get("contact_forces", series["contact_force"][:, None])
    offsets = series.get("pantograph_offset", np.zeros(positions.shape[1]))
    filtered = lowpass(forces, float(t[1] - t[0]))
    sx = series["support_x"]
    if passages is None:
        passages = passage_uplift(sx, series["support_uplift"], positions)
    out = []
    for k in range(positions.shape[1]):
        x, f = positions[:, k], forces[:, k]
        sec = section if section is not None else default_section(span_length, n_spans, line_start(x), float(x[-1]),
                                                                  supports)
        passage = passages[k]
        inside = (sx >= sec[0]) & (sx <= sec[1]) & np.isfinite(passage)
        out.append({"index": k + 1, "offset_m": float(offsets[k]), "analysis_section_m": [float(sec[0]), float(sec[1])],
                    "contact_force": contact_statistics(t, x, f, sec, filtered[:, k]),
                    "uplift_at_support_max": float(passage[inside].max()) if inside.any() else None,
                    "spans": span_statistics(t, x, f, span_length, n_spans, filtered[:, k], supports)})
    return out


def analyze(series: dict[str, np.ndarray], span_length: float, n_spans: int,
            section: tuple[float, float] | None = None, supports: Supports | None = None) -> dict[str, Any]:
    """Every statistic of a run from its series (the keys of timeseries.npz). The top-level
    contact-force, uplift and span blocks are the leading pantograph's (as with one pantograph; the
    uplift during its passage, which with one pantograph is the whole run);
    ``pantographs`` holds one block per pantograph (:func:`pantograph_statistics`), each over its own
    default section unless ``section`` is given; every support has its largest uplift over the run
    and during each pantograph's passage."""
    t, x = series["time"], series["position"]
    positions = series.get("positions", x[:, None])
    passages = passage_uplift(series["support_x"], series["support_uplift"], positions)
    pantographs = pantograph_statistics(series, span_length, n_spans, section, supports, passages)
    leading = pantographs[0]
    lo, hi = leading["analysis_section_m"]
    per_support, _ = support_uplift(series["support_x"], series["support_uplift"], (lo, hi))
    for i, entry in enumerate(per_support):
        entry["uplift_max_per_passage"] = [_finite_or_none(p[i]) for p in passages]
    uplift_max = leading["uplift_at_support_max"]
    droppers = dropper_statistics(t, series["dropper_force"], series["dropper_static_force"])
    for j, d in enumerate(droppers):
        d.update(span=int(series["dropper_span"][j]), index=int(series["dropper_index"][j]),
                 x=float(series["dropper_x"][j]))
    return {"analysis_section_m": [lo, hi],
            "contact_force": leading["contact_force"],
            "uplift_at_support_max": uplift_max,
            "supports": per_support,
            "spans": leading["spans"],
            "pantographs": pantographs,
            "droppers": droppers}
