"""Statistics of a run: contact force filtered to 0–20 Hz over an analysis section, uplift, droppers."""
from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt

CUTOFF_HZ = 20.0
FILTER_ORDER = 4


def lowpass(signal: np.ndarray, sample_time: float, cutoff: float = CUTOFF_HZ) -> np.ndarray:
    """Zero-phase Butterworth low-pass (order 4, applied forward and backward) of a uniformly
    sampled signal; ``sample_time`` in s, ``cutoff`` in Hz."""
    fs = 1.0 / sample_time
    if cutoff >= 0.5 * fs:
        raise ValueError(f"cutoff {cutoff} Hz is not below the Nyquist frequency {0.5 * fs} Hz")
    sos = butter(FILTER_ORDER, cutoff, fs=fs, output="sos")
    return sosfiltfilt(sos, signal)


def default_section(span_length: float, n_spans: int, start: float, end: float) -> tuple[float, float]:
    """Analysis section: the travelled part of the line without two spans at each line end (one on
    lines of fewer than six spans), where the pinned wire ends disturb the result."""
    margin = (2 if n_spans >= 6 else 1) * span_length
    low = max(start, margin)
    high = min(end, n_spans * span_length - margin)
    if high <= low:
        raise ValueError(f"no analysis section left between {low:.1f} m and {high:.1f} m")
    return low, high


def contact_statistics(time: np.ndarray, position: np.ndarray, force: np.ndarray,
                       section: tuple[float, float]) -> dict[str, float]:
    """Mean, σ, Fm ± 3σ, max and min of the 0–20 Hz contact force within ``section`` (m), and the
    percentage of samples without contact in the unfiltered force there."""
    filtered = lowpass(force, float(time[1] - time[0]))
    sel = (position >= section[0]) & (position <= section[1])
    f = filtered[sel]
    mean, std = float(f.mean()), float(f.std())
    return {"mean": mean, "std": std, "stat_max": mean + 3 * std, "stat_min": mean - 3 * std,
            "max": float(f.max()), "min": float(f.min()),
            "loss_pct": float(100.0 * np.mean(force[sel] <= 0.0))}
