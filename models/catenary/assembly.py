"""DOF numbering and vectorized sparse assembly.

The two wires share node stations; the DOFs of one station are numbered together
(contact wire, then messenger wire), so a wire element couples two neighbouring stations and the
half-bandwidth of every matrix is ``2·(DOFs per station) − 1``.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

CONTACT, MESSENGER = 0, 1


class DofMap:
    """DOFs of the planar two-wire model.

    Per node: ``w`` (vertical, m) and ``t`` (rotation, rad), plus ``u`` (horizontal, m) first when
    ``with_axial``. Both wires are pinned (``u`` and ``w`` fixed) at the first and last station
    (``w`` kept with ``free_ends``); constrained DOFs are removed and :meth:`index` returns -1 for them.
    """

    def __init__(self, n_stations: int, with_axial: bool, free_ends: bool = False):
        """``free_ends``: the wires' vertical DOFs at the line's ends are kept (an absorbing end
        holds them with springs and dampers instead of pinning them)."""
        self.n_stations = n_stations
        self.components = ("u", "w", "t") if with_axial else ("w", "t")
        self.per_wire = len(self.components)
        self.per_station = 2 * self.per_wire
        n_full = n_stations * self.per_station
        fixed = np.zeros(n_full, dtype=bool)
        pinned = [c for c in (("u", "w") if with_axial else ("w",)) if not (free_ends and c == "w")]
        for wire in (CONTACT, MESSENGER):
            for comp in pinned:
                fixed[self._full(wire, comp, np.array([0, n_stations - 1]))] = True
        self.reduced = np.full(n_full, -1, dtype=np.int64)
        self.reduced[~fixed] = np.arange(int((~fixed).sum()))
        self.n = int((~fixed).sum())

    def _full(self, wire: int, comp: str, stations: np.ndarray) -> np.ndarray:
        return np.asarray(stations) * self.per_station + wire * self.per_wire + self.components.index(comp)

    def index(self, wire: int, comp: str, stations: np.ndarray | int) -> np.ndarray:
        """Reduced DOF indices (-1 where constrained) of component ``comp`` of ``wire`` at ``stations``."""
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


def wire_element_dofs(dof_map: DofMap, wire: int) -> np.ndarray:
    """Per wire element, the bending DOFs ``[w1, θ1, w2, θ2]``, shape (ns - 1, 4)."""
    s = np.arange(dof_map.n_stations - 1)
    w, t = dof_map.index(wire, "w", s), dof_map.index(wire, "t", s)
    w2, t2 = dof_map.index(wire, "w", s + 1), dof_map.index(wire, "t", s + 1)
    return np.stack([w, t, w2, t2], axis=1)
