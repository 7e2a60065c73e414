"""Element matrices, vectorized over elements.

Every function takes arrays of element properties (shape ``(n,)``) and returns stacked matrices of
shape ``(n, k, k)``. Planar beam DOF order per element: ``[w1, θ1, w2, θ2]`` (vertical displacement
in m, rotation in rad, counter-clockwise, so θ = dw/dx); bar DOF order ``[a1, a2]`` along its axis.

Euler–Bernoulli beam with axial tension T (geometric stiffness, exact for the cubic Hermite field)::

    K = EI/l³ [[12, 6l, -12, 6l], [6l, 4l², -6l, 2l²], [-12, -6l, 12, -6l], [6l, 2l², -6l, 4l²]]
      + T/(30 l) [[36, 3l, -36, 3l], [3l, 4l², -3l, -l²], [-36, -3l, 36, -3l], [3l, -l², -3l, 4l²]]
    M = ρA l/420 [[156, 22l, 54, -13l], [22l, 4l², 13l, -3l²], [54, 13l, 156, -22l], [-13l, -3l², -22l, 4l²]]
"""
from __future__ import annotations

import numpy as np


def _as_array(*values: np.ndarray | float) -> list[np.ndarray]:
    arrays = np.broadcast_arrays(*[np.asarray(v, dtype=float) for v in values])
    return [np.atleast_1d(a) for a in arrays]


def beam_bending_stiffness(length: np.ndarray, EI: np.ndarray | float) -> np.ndarray:
    """Bending stiffness of Euler–Bernoulli beam elements, N/m etc., shape (n, 4, 4)."""
    l, ei = _as_array(length, EI)
    k = np.empty((l.size, 4, 4))
    c = ei / l**3
    k[:, 0] = np.stack([12 * c, 6 * l * c, -12 * c, 6 * l * c], axis=1)
    k[:, 1] = np.stack([6 * l * c, 4 * l**2 * c, -6 * l * c, 2 * l**2 * c], axis=1)
    k[:, 2] = np.stack([-12 * c, -6 * l * c, 12 * c, -6 * l * c], axis=1)
    k[:, 3] = np.stack([6 * l * c, 2 * l**2 * c, -6 * l * c, 4 * l**2 * c], axis=1)
    return k


def beam_geometric_stiffness(length: np.ndarray, tension: np.ndarray | float) -> np.ndarray:
    """Geometric (tension) stiffness T∫N'ᵀN'dx of cubic beam elements, shape (n, 4, 4)."""
    l, t = _as_array(length, tension)
    k = np.empty((l.size, 4, 4))
    c = t / (30 * l)
    k[:, 0] = np.stack([36 * c, 3 * l * c, -36 * c, 3 * l * c], axis=1)
    k[:, 1] = np.stack([3 * l * c, 4 * l**2 * c, -3 * l * c, -(l**2) * c], axis=1)
    k[:, 2] = np.stack([-36 * c, -3 * l * c, 36 * c, -3 * l * c], axis=1)
    k[:, 3] = np.stack([3 * l * c, -(l**2) * c, -3 * l * c, 4 * l**2 * c], axis=1)
    return k


def beam_mass(length: np.ndarray, mass_per_length: np.ndarray | float) -> np.ndarray:
    """Consistent mass of cubic beam elements (transverse motion), kg, shape (n, 4, 4)."""
    l, m = _as_array(length, mass_per_length)
    k = np.empty((l.size, 4, 4))
    c = m * l / 420
    k[:, 0] = np.stack([156 * c, 22 * l * c, 54 * c, -13 * l * c], axis=1)
    k[:, 1] = np.stack([22 * l * c, 4 * l**2 * c, 13 * l * c, -3 * l**2 * c], axis=1)
    k[:, 2] = np.stack([54 * c, 13 * l * c, 156 * c, -22 * l * c], axis=1)
    k[:, 3] = np.stack([-13 * l * c, -3 * l**2 * c, -22 * l * c, 4 * l**2 * c], axis=1)
    return k


def beam_uniform_load(length: np.ndarray, load_per_length: np.ndarray | float) -> np.ndarray:
    """Consistent nodal loads of a uniform transverse load q (N/m), shape (n, 4)."""
    l, q = _as_array(length, load_per_length)
    return np.stack([q * l / 2, q * l**2 / 12, q * l / 2, -q * l**2 / 12], axis=1)


def bar_stiffness(length: np.ndarray, axial_stiffness: np.ndarray | float) -> np.ndarray:
    """Axial stiffness k·[[1, -1], [-1, 1]] of bar elements (k = EA/l), shape (n, 2, 2)."""
    l, k = _as_array(length, axial_stiffness)
    out = np.empty((l.size, 2, 2))
    out[:, 0, 0] = out[:, 1, 1] = k
    out[:, 0, 1] = out[:, 1, 0] = -k
    return out


def bar_mass(length: np.ndarray, mass_per_length: np.ndarray | float) -> np.ndarray:
    """Consistent axial mass ρA·l/6·[[2, 1], [1, 2]] of bar elements, shape (n, 2, 2)."""
    l, m = _as_array(length, mass_per_length)
    out = np.empty((l.size, 2, 2))
    out[:, 0, 0] = out[:, 1, 1] = m * l / 3
    out[:, 0, 1] = out[:, 1, 0] = m * l / 6
    return out


def frame_matrices(length: np.ndarray, EA: np.ndarray | float, EI: np.ndarray | float,
                   tension: np.ndarray | float, mass_per_length: np.ndarray | float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Planar frame (beam) elements in local DOFs ``[a1, t1, θ1, a2, t2, θ2]`` (axial, transverse,
    rotation): stiffness EA/l on the axial DOFs, bending EI and tension geometric stiffness on the
    transverse ones, consistent mass for both. Returns (K, M), each shape (n, 6, 6)."""
    l, ea, ei, t, m = _as_array(length, EA, EI, tension, mass_per_length)
    k = np.zeros((l.size, 6, 6))
    mm = np.zeros((l.size, 6, 6))
    axial, bend = [0, 3], [1, 2, 4, 5]
    ka = bar_stiffness(l, ea / l)
    kb = beam_bending_stiffness(l, ei) + beam_geometric_stiffness(l, t)
    ma, mb = bar_mass(l, m), beam_mass(l, m)
    for i, gi in enumerate(axial):
        for j, gj in enumerate(axial):
            k[:, gi, gj] = ka[:, i, j]
            mm[:, gi, gj] = ma[:, i, j]
    for i, gi in enumerate(bend):
        for j, gj in enumerate(bend):
            k[:, gi, gj] = kb[:, i, j]
            mm[:, gi, gj] = mb[:, i, j]
    return k, mm


def hermite(xi: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite shape functions at local coordinate xi ∈ [0, 1] of an element of given length.

    Returns (N, dN/dx) for the DOFs ``[w1, θ1, w2, θ2]``: w(x) = N·q and w'(x) = dN·q.
    """
    l, xi = float(length), float(xi)
    x2 = xi * xi
    x3 = x2 * xi
    n = np.array((1 - 3 * x2 + 2 * x3, l * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, l * (x3 - x2)))
    dn = np.array(((-6 * xi + 6 * x2) / l, 1 - 4 * xi + 3 * x2, (6 * xi - 6 * x2) / l, 3 * x2 - 2 * xi))
    return n, dn
