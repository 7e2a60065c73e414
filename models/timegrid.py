"""The time grids of a run: every time is t0 + n·dt from an integer counter, and every coarser
grid (exchange period, output step, FMU step size) is a whole multiple of the internal step."""
from __future__ import annotations

import math

from models.params import ParameterError

#: relative tolerance of "a whole multiple"
TOLERANCE = 1e-9


def whole_multiple(name: str, value: float, step: float, step_name: str = "the time step") -> int:
    """k with value = k·step (k ≥ 1); raises ParameterError naming ``name`` otherwise."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(name, value, "must be a finite number > 0")
    k = int(round(value / step))
    if k < 1 or abs(k * step - value) > TOLERANCE * max(value, step):
        raise ParameterError(name, value, f"must be a whole multiple of {step_name} {step!r} s")
    return k


def step_count(duration: float, step: float) -> int:
    """Number of whole steps of size ``step`` in ``duration``: a run never goes past its duration
    (a duration a hair below a whole number of steps, from round-off, still counts that step)."""
    return int(math.floor(duration / step + 1e-6))


def on_line(position: float, length: float) -> float:
    """``position`` (m), with a round-off overshoot past the line's end (``length``) taken back."""
    return length if length < position <= length * (1.0 + 1e-12) else position
