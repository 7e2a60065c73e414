"""Stations (node positions shared by the wires) of a line, and where the stitch wires run."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.catenary.assembly import MESSENGER, STITCH
from models.catenary.params import LineGeometry


@dataclass(frozen=True)
class Stations:
    """Node stations along the line, shared by the contact and messenger wires.

    x: positions, m, shape (ns,); support: station index of each support, shape (n_spans + 1,);
    dropper: station index of each dropper, shape (nd,); dropper_span, dropper_index: the span
    (0-based) and the position in its span (0-based) of each dropper; design_offset: contact wire
    design offset from its support height (minus the presag, plus the irregularity), m, shape (ns,);
    dropper_wire: the wire each dropper hangs from (MESSENGER, or STITCH within a stitch wire);
    stitch_ends: the stations of the two clamps of each stitch wire, shape (n_stitch, 2) (none on a
    simple catenary).
    """

    x: np.ndarray
    support: np.ndarray
    dropper: np.ndarray
    dropper_span: np.ndarray
    dropper_index: np.ndarray
    design_offset: np.ndarray
    dropper_wire: np.ndarray
    stitch_ends: np.ndarray

    @property
    def n(self) -> int:
        return self.x.size

    @property
    def element_lengths(self) -> np.ndarray:
        return np.diff(self.x)


def build_stations(line: LineGeometry, stitch_length: float | None = None) -> Stations:
    """Place nodes on every support and dropper, and split each gap between them into
    ``max(1, round(gap / element_length))`` equal elements, or into elements graded towards the
    droppers when ``clamp_element_length`` is set (:meth:`LineGeometry.gap_element_sizes`); a line
    described span by span gets each span's own length and droppers. With a stitch wire of
    ``stitch_length`` (m) at every interior support, its clamps are nodes too."""
    if not line.uniform or stitch_length is not None:
        return _stations_by_span(line, stitch_length)
    marks = np.concatenate([[0.0], np.asarray(line.dropper_positions), [line.span_length]])
    span_x, n_el = _span_stations(marks, line.gap_element_sizes())
    per_span = span_x.size - 1
    spans = np.arange(line.n_spans)
    x = (spans[:, None] * line.span_length + span_x[None, :-1]).ravel()
    x = np.append(x, line.n_spans * line.span_length)
    support = np.arange(line.n_spans + 1) * per_span
    mark_station = np.concatenate([[0], np.cumsum(n_el)])[1:-1]   # dropper stations in a span
    nd = len(line.dropper_positions)
    dropper = (spans[:, None] * per_span + mark_station[None, :]).ravel()
    xi = (x - np.floor(x / line.span_length).clip(max=line.n_spans - 1) * line.span_length) / line.span_length
    design = -4.0 * line.presag * xi * (1.0 - xi)
    if not line.irregularity.none:
        design = design + line.irregularity.deviation(x, line.length)
    return Stations(x=x, support=support, dropper=dropper,
                    dropper_span=np.repeat(spans, nd), dropper_index=np.tile(np.arange(nd), line.n_spans),
                    design_offset=design, dropper_wire=np.full(dropper.size, MESSENGER),
                    stitch_ends=np.zeros((0, 2), dtype=np.int64))


def _span_stations(marks: np.ndarray, sizes: list[list[float]]) -> tuple[np.ndarray, np.ndarray]:
    """The stations of one span from its marks (0, droppers, length) and the element sizes of each
    gap: local positions (both ends included) and the element count of each gap."""
    n_el = np.array([len(g) for g in sizes])
    local = [np.array([0.0])]
    for start, gap, elements in zip(marks[:-1], np.diff(marks), sizes):
        ends = np.cumsum(elements)
        ends[-1] = gap                                   # the next mark exactly
        local.append(start + ends)
    return np.concatenate(local), n_el


def _stations_by_span(line: LineGeometry, stitch_length: float | None = None) -> Stations:
    """:func:`build_stations` for a line described span by span (or stitched)."""
    supports_x = line.support_positions()
    xs: list[np.ndarray] = []
    sag_all: list[np.ndarray] = []
    support: list[int] = []
    dropper: list[int] = []
    dropper_span: list[int] = []
    dropper_index: list[int] = []
    clamp: list[int] = []
    count = 0
    for i, length in enumerate(line.lengths()):
        marks, is_dropper = line.span_marks(i, stitch_length)
        span_x, n_el = _span_stations(np.array(marks), line.gap_element_sizes(i, stitch_length))
        mark_station = count + np.concatenate([[0], np.cumsum(n_el)])
        support.append(count)
        dropper.extend(mark_station[1:-1][np.array(is_dropper[1:-1], dtype=bool)])
        clamp.extend(mark_station[1:-1][~np.array(is_dropper[1:-1], dtype=bool)])
        n_droppers = len(line.span_droppers(i))
        dropper_span.extend([i] * n_droppers)
        dropper_index.extend(range(n_droppers))
        xs.append(supports_x[i] + span_x[:-1])
        xi = span_x[:-1] / length
        sag_all.append(-4.0 * line.span_presags()[i] * xi * (1.0 - xi))
        count += span_x.size - 1
    support.append(count)
    x = np.append(np.concatenate(xs), supports_x[-1])
    design = np.append(np.concatenate(sag_all), 0.0)
    if not line.irregularity.none:
        design = design + line.irregularity.deviation(x, line.length)
    drop = np.array(dropper, dtype=np.int64)
    wire = np.full(drop.size, MESSENGER)
    ends = np.zeros((0, 2), dtype=np.int64)
    if stitch_length is not None:
        half = 0.5 * stitch_length
        interior = np.array(support[1:-1], dtype=np.int64)
        # each clamp's station (a clamp that falls on a dropper is that dropper's station)
        left = [int(np.argmin(np.abs(x - (x[s] - half)))) for s in interior]
        right = [int(np.argmin(np.abs(x - (x[s] + half)))) for s in interior]
        ends = np.stack([left, right], axis=1).astype(np.int64) if interior.size else ends
        for a, b in ends:
            wire[(drop > a) & (drop < b)] = STITCH
        assert set(clamp) <= set(ends.ravel().tolist())
    return Stations(x=x, support=np.array(support), dropper=drop,
                    dropper_span=np.array(dropper_span, dtype=np.int64),
                    dropper_index=np.array(dropper_index, dtype=np.int64), design_offset=design,
                    dropper_wire=wire, stitch_ends=ends)
