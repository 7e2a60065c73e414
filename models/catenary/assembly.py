"""DOF numbering and vectorized sparse assembly.

The wires share node stations; the DOFs of one station are numbered together (contact wire, then
messenger wire, then the stitch wire on a stitched line), so a wire element couples two
neighbouring stations and the half-bandwidth of every matrix is at most
``2·(DOFs per station) − 1``.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

CONTACT, MESSENGER, STITCH = 0, 1, 2


class DofMap:
    """DOFs of the planar catenary model.

    Per node: ``w`` (vertical, m) and ``t`` (rotation, rad), plus ``u`` (horizontal, m) first when
    ``with_axial``. Both wires are pinned (``u`` and ``w`` fixed) at the first and last station
    (``w`` kept with ``free_ends``); constrained DOFs are removed and :meth:`index` returns -1 for them.
    A stitch wire runs between its two clamp stations (``stitch_ends``): it has DOFs at the stations
    between them, and at the clamps its ``u`` and ``w`` are the messenger's (the clamp holds it to
    the messenger and lets it turn).
    """

    def __init__(self, n_stations: int, with_axial: bool, free_ends: bool = False,
                 stitch_ends: np.ndarray | None = None):
        """``free_ends``: the wires' vertical DOFs at the line's ends are kept (an absorbing end
        holds them with springs and dampers instead of pinning them); ``stitch_ends``: the clamp
        stations of each stitch wire, shape (n_stitch, 2)."""
        self.n_stations = n_stations
        self.components = ("u", "w", "t") if with_axial else ("w", "t")
        self.per_wire = len(self.components)
        ends = np.zeros((0, 2), dtype=np.int64) if stitch_ends is None else np.asarray(stitch_ends, dtype=np.int64)
        self.wires = (CONTACT, MESSENGER, STITCH) if ends.size else (CONTACT, MESSENGER)
        self.per_station = len(self.wires) * self.per_wire
        #: the stations where a stitch wire runs (its clamps included)
        self.stitch_stations = np.zeros(n_stations, dtype=bool)
        for a, b in ends:
            self.stitch_stations[a:b + 1] = True
        n_full = n_stations * self.per_station
        fixed = np.zeros(n_full, dtype=bool)
        translations = ("u", "w") if with_axial else ("w",)
        pinned = [c for c in translations if not (free_ends and c == "w")]
        for wire in (CONTACT, MESSENGER):
            for comp in pinned:
                fixed[self._full(wire, comp, np.array([0, n_stations - 1]))] = True
        clamps = ends.ravel()
        if ends.size:
            for comp in self.components:
                fixed[self._full(STITCH, comp, np.flatnonzero(~self.stitch_stations))] = True
            for comp in translations:
                fixed[self._full(STITCH, comp, clamps)] = True
        self.reduced = np.full(n_full, -1, dtype=np.int64)
        self.reduced[~fixed] = np.arange(int((~fixed).sum()))
        self.n = int((~fixed).sum())
        for comp in translations if ends.size else ():
            self.reduced[self._full(STITCH, comp, clamps)] = self.reduced[self._full(MESSENGER, comp, clamps)]

    def _full(self, wire: int | np.ndarray, comp: str, stations: np.ndarray) -> np.ndarray:
        return np.asarray(stations) * self.per_station + wire * self.per_wire + self.components.index(comp)

    def index(self, wire: int | np.ndarray, comp: str, stations: np.ndarray | int) -> np.ndarray:
        """Reduced DOF indices (-1 where constrained) of component ``comp`` of ``wire`` (one wire,
        or one per station) at ``stations``."""
        return self.reduced[self._full(wire, comp, np.asarray(stations))]

    @property
    def half_bandwidth(self) -> int:
        return 2 * self.per_station - 1


def assemble_matrix(dofs: np.ndarray, matrices: np.ndarray, n: int) -> sp.csr_matrix:
    """Sum element matrices ``(ne, k, k)`` into an ``n × n`` CSR matrix; DOF -1 entries are dropped."""
    dofs = np.asarray(dofs)
    rows = np.broadcast_to(dofs[:, :, None], matrices.shape)
    cols = np.broadcast_to(dofs[:, None, :], matrices.shape)
    keep = (rows >= 0) & (cols >= 0)
    return sp.coo_matrix((matrices[keep], (rows[keep], cols[keep])), shape=(n, n)).tocsr()


def assemble_vector(dofs: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """Sum element vectors ``(ne, k)`` into a length-``n`` vector; DOF -1 entries are dropped."""
    dofs = np.asarray(dofs).ravel()
    values = np.asarray(values, dtype=float).ravel()
    keep = dofs >= 0
    out = np.zeros(n)
    np.add.at(out, dofs[keep], values[keep])
    return out


def diagonal(dofs: np.ndarray, values: np.ndarray, n: int) -> sp.csr_matrix:
    """Lumped masses or grounded springs on single DOFs as a diagonal matrix."""
    return sp.diags(assemble_vector(dofs, values, n)).tocsr()


def to_banded_upper(matrix: sp.spmatrix, half_bandwidth: int) -> np.ndarray:
    """Symmetric matrix in LAPACK upper banded storage ``ab[u + i - j, j] = A[i, j]`` (i ≤ j)."""
    coo = sp.triu(matrix).tocoo()
    if coo.nnz and (coo.col - coo.row).max() > half_bandwidth:
        raise ValueError(f"matrix bandwidth {(coo.col - coo.row).max()} exceeds {half_bandwidth}")
    ab = np.zeros((half_bandwidth + 1, matrix.shape[0]))
    np.add.at(ab, (half_bandwidth + coo.row - coo.col, coo.col), coo.data)
    return ab


def wire_elements(dof_map: DofMap, wire: int) -> np.ndarray:
    """The elements (the index of their left station) of ``wire``: every station gap for the
    contact and messenger wires, the gaps within each stitch wire for the stitch wire."""
    s = np.arange(dof_map.n_stations - 1)
    if wire != STITCH:
        return s
    inside = dof_map.stitch_stations
    return s[inside[s] & inside[s + 1]]


def wire_element_dofs(dof_map: DofMap, wire: int) -> np.ndarray:
    """Per element of ``wire`` (:func:`wire_elements`), the bending DOFs ``[w1, θ1, w2, θ2]``,
    shape (ne, 4)."""
    s = wire_elements(dof_map, wire)
    w, t = dof_map.index(wire, "w", s), dof_map.index(wire, "t", s)
    w2, t2 = dof_map.index(wire, "w", s + 1), dof_map.index(wire, "t", s + 1)
    return np.stack([w, t, w2, t2], axis=1)
