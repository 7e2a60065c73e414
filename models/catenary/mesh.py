"""Element sizes between two nodes of a wire: uniform, or graded towards the dropper clamps.

A dropper that snaps taut after going slack drives an impact of a few milliseconds into the
wires; the wire mass that takes part in it lies within c·t ≈ 0.5 m of the clamp. Grading puts
elements of ``clamp_element_length`` at a dropper node, growing by ``grading_ratio`` per element up
to ``element_length`` away from it, so that the impact is resolved where it happens without
refining the whole line.
"""
from __future__ import annotations


def gap_sizes(gap: float, element_length: float, clamp_element_length: float | None = None,
              grading_ratio: float = 1.5, *, left: bool = False, right: bool = False) -> list[float]:
    """The element lengths (m, summing to ``gap``) between two nodes ``gap`` apart, graded from
    ``clamp_element_length`` at the ends marked ``left`` / ``right`` (dropper nodes) up to
    ``element_length``; uniform where nothing is graded."""
    if clamp_element_length is None or clamp_element_length >= element_length or not (left or right):
        n = max(1, round(gap / element_length))
        return [gap / n] * n
    ramp: list[float] = []
    size = clamp_element_length
    while size < element_length:
        ramp.append(size)
        size *= grading_ratio
    lhs = list(ramp) if left else []
    rhs = list(ramp) if right else []
    while sum(lhs) + sum(rhs) > gap and (lhs or rhs):   # a short gap: shorten the longer ramp
        (lhs if len(lhs) >= len(rhs) else rhs).pop()
    middle = gap - sum(lhs) - sum(rhs)
    n = max(1, round(middle / element_length)) if middle >= clamp_element_length else 0
    sizes = lhs + ([middle / n] * n if n > 0 else []) + rhs[::-1]   # no middle: the ramps stretched
    if not sizes:
        return [gap]
    scale = gap / sum(sizes)
    return [s * scale for s in sizes]
