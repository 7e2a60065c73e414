"""The compiled kernels of the catenary step (numba): see :mod:`models.catenary.compiled`.

Importing this module needs numba; :func:`models.catenary.compiled.load` imports it (after
pointing numba's cache at :func:`models.catenary.compiled.cache_dir`), and falls back to the numpy
step when that fails. Every kernel is one pass over the DOF vector (or the switching elements),
written as plain loops, compiled at its first call or loaded from the cache. This module imports
nothing of the package: the FMUs bundle the package under another name, and the same source
text keeps one cache entry for both.
"""
from __future__ import annotations

from typing import Any

import numba
import numpy as np

jit = numba.njit(cache=True, nogil=True, error_model="numpy")


def diagonals(matrix: Any, kd: int) -> np.ndarray:
    """The upper diagonals of a symmetric sparse matrix, ``diag[d, i] = A[i, i + d]``, shape (kd + 1, n):
    the layout :func:`predict` multiplies by, one contiguous pass per diagonal."""
    coo = matrix.tocoo()
    upper = coo.col >= coo.row
    if (coo.col[upper] - coo.row[upper]).max(initial=0) > kd:
        raise ValueError(f"matrix bandwidth exceeds {kd}")
    out = np.zeros((kd + 1, matrix.shape[0]))
    np.add.at(out, (coo.col[upper] - coo.row[upper], coo.row[upper]), coo.data[upper])
    return out


@jit
def solve_unit(unit: np.ndarray, inv_diag2: np.ndarray, kd: int, rhs: np.ndarray) -> None:
    """Solve K_eff x = rhs in place, K_eff = Wᵀ D² W with W unit upper triangular in upper banded
    storage (``unit``) and ``inv_diag2`` = D⁻²: Wᵀ z = rhs, z ← D⁻² z, W x = z."""
    n = rhs.size
    for j in range(n):                                 # Wᵀ z = rhs (column j of W is row j of Wᵀ)
        acc = rhs[j]
        for i in range(max(0, j - kd), j):
            acc -= unit[kd + i - j, j] * rhs[i]
        rhs[j] = acc
    for j in range(n):
        rhs[j] *= inv_diag2[j]
    for j in range(n - 1, -1, -1):                     # W x = z, column by column from the end
        xj = rhs[j]
        for i in range(max(0, j - kd), j):
            rhs[i] -= unit[kd + i - j, j] * xj


@jit
def advance(state: np.ndarray, x_new: np.ndarray, update: np.ndarray, out: np.ndarray) -> None:
    """The state at t_{n+1}: out = [x_new; v_new; a_new] with [v_new; a_new] = update·[x_new − x; v; a]."""
    n = x_new.size
    for j in range(n):
        dx = x_new[j] - state[0, j]
        v, a = state[1, j], state[2, j]
        out[0, j] = x_new[j]
        out[1, j] = update[0, 0] * dx + update[0, 1] * v + update[0, 2] * a
        out[2, j] = update[1, 0] * dx + update[1, 1] * v + update[1, 2] * a


@jit
def offsets(state: np.ndarray, x_free: np.ndarray, dofs: np.ndarray, signs: np.ndarray, f0: np.ndarray,
            damping: np.ndarray, h_coef: np.ndarray, kappa: np.ndarray, kt: np.ndarray) -> np.ndarray:
    """The switching elements' complementarity offsets at zero contact force:
    (F0 + c·(h·[δ; δ̇; δ̈]) + κ·δ(x_free)) / kt, δ = Bᵀ· per element."""
    m = f0.size
    q = np.empty(m)
    for e in range(m):
        d0, d1 = dofs[e, 0], dofs[e, 1]
        s0, s1 = signs[e, 0], signs[e, 1]
        h = 0.0
        for r in range(3):
            h += h_coef[r] * (state[r, d0] * s0 + state[r, d1] * s1)
        q[e] = (f0[e] + damping[e] * h + kappa[e] * (x_free[d0] * s0 + x_free[d1] * s1)) / kt[e]
    return q


@jit
def element_forces(x: np.ndarray, v: np.ndarray, dofs: np.ndarray, signs: np.ndarray, f0: np.ndarray,
                   stiffness: np.ndarray, damping: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Every piecewise-linear element's force: F0 + k·δ + c·δ̇ + λ."""
    m = f0.size
    out = np.empty(m)
    for e in range(m):
        d0, d1 = dofs[e, 0], dofs[e, 1]
        s0, s1 = signs[e, 0], signs[e, 1]
        out[e] = (f0[e] + stiffness[e] * (x[d0] * s0 + x[d1] * s1) + damping[e] * (v[d0] * s0 + v[d1] * s1)
                  + lam[e])
    return out


@jit
def predict(state: np.ndarray, coef: np.ndarray, m_diag: np.ndarray, a_over_b: float, inv_b: float,
            c_over_b: float, kd: int, end_dofs: np.ndarray, end_c: np.ndarray, pc: np.ndarray, lam: np.ndarray,
            bl_dofs: np.ndarray, bl_signs: np.ndarray, af: float, load_dofs: np.ndarray, load_values: np.ndarray,
            unit: np.ndarray, inv_diag2: np.ndarray, nl_dofs: np.ndarray, nl_signs: np.ndarray, f0: np.ndarray,
            damping: np.ndarray, h_coef: np.ndarray, kappa: np.ndarray, kt: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """The first phase of a step (:meth:`CatenaryStepper.predict`) in one call: x_free, the
    solution with the known right-hand side r_n (the t_n share αf of the corrections and of the
    contact loads included), and the offsets q.

    With K_eff = a·M + b·K + c_eff·C_end (C_end the dampers outside Rayleigh's C), r_n = M·ym +
    K·yk + C_end·pc·S becomes M·(ym − (a/b)·yk) + K_eff·yk/b + C_end·(pc·S − (c_eff/b)·yk), so that
    x_free = K_eff⁻¹·[M·(ym − (a/b)·yk) + the sparse parts] + yk/b: no product with K, whose
    diagonals would be a fifth of the step's working set (``inv_b`` = 1/b, ``c_over_b`` = c_eff/b)."""
    n = state.shape[1]
    ym = np.empty(n)
    yk = np.empty(n)
    for j in range(n):
        x, v, a = state[0, j], state[1, j], state[2, j]
        ykj = coef[1, 0] * x + coef[1, 1] * v + coef[1, 2] * a
        ym[j] = coef[0, 0] * x + coef[0, 1] * v + coef[0, 2] * a - a_over_b * ykj
        yk[j] = ykj
    rhs = np.empty(n)
    for i in range(n):
        rhs[i] = m_diag[0, i] * ym[i]
    for d in range(1, kd + 1):
        dm = m_diag[d]
        for i in range(n - d):                         # above the diagonal: M[i, i+d]·y[i+d]
            rhs[i] += dm[i] * ym[i + d]
        for i in range(n - d):                         # below it, by symmetry
            rhs[i + d] += dm[i] * ym[i]
    for e in range(end_dofs.size):
        d = end_dofs[e]
        rhs[d] += end_c[e] * (pc[0] * state[0, d] + pc[1] * state[1, d] + pc[2] * state[2, d] - c_over_b * yk[d])
    if af != 0.0:
        for e in range(lam.size):
            if lam[e] != 0.0:
                rhs[bl_dofs[e, 0]] -= af * bl_signs[e, 0] * lam[e]
                rhs[bl_dofs[e, 1]] -= af * bl_signs[e, 1] * lam[e]
        for i in range(load_dofs.size):
            rhs[load_dofs[i]] += af * load_values[i]
    solve_unit(unit, inv_diag2, kd, rhs)
    for j in range(n):
        rhs[j] += yk[j] * inv_b
    return rhs, offsets(state, rhs, nl_dofs, nl_signs, f0, damping, h_coef, kappa, kt)


@jit
def influence_rows(unit: np.ndarray, inv_diag2: np.ndarray, kd: int, cols: np.ndarray, nl_dofs: np.ndarray,
                   nl_signs: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K_eff⁻¹e_j for every DOF j of ``cols``, as the rows of gt (one more row, of zeros, at the
    end), the switching elements' extensions Bᵀ·K_eff⁻¹e_j as the columns of btg (one more column
    of zeros), and the window [lo, hi) of each row outside which it is zero: what
    :meth:`CatenaryStepper._load_chunk` keeps.

    K_eff⁻¹ of an implicit step decays within metres, so each substitution stops where the row
    has fallen below ``tol`` of its largest value for more than kd entries in a row (``tol`` =
    1e-40: what is left out lies 24 orders of magnitude below the round-off of what is kept). The
    forward substitution of a unit vector starts at its DOF (everything before is zero)."""
    n = inv_diag2.size
    c = cols.size
    m = nl_dofs.shape[0]
    gt = np.zeros((c + 1, n))
    btg = np.zeros((m, c + 1))
    window = np.zeros((c + 1, 2), dtype=np.int64)
    for r in range(c):
        x = gt[r]
        j0 = cols[r]
        x[j0] = 1.0
        end = n
        small = 0
        for j in range(j0 + 1, n):                     # Wᵀ z = e_j0, |z| falling from 1
            acc = 0.0
            for i in range(max(j0, j - kd), j):
                acc -= unit[kd + i - j, j] * x[i]
            x[j] = acc
            if abs(acc) < tol:
                small += 1
                if small > kd:
                    end = j + 1
                    break
            else:
                small = 0
        peak = 0.0
        for j in range(j0, end):
            x[j] *= inv_diag2[j]
            peak = max(peak, abs(x[j]))
        lo = 0
        small = 0
        for j in range(end - 1, -1, -1):               # W x = D⁻² z
            xj = x[j]
            if j < j0:
                if abs(xj) < tol * peak:
                    small += 1
                    if small > kd:
                        lo = j
                        break
                else:
                    small = 0
            for i in range(max(0, j - kd), j):
                x[i] -= unit[kd + i - j, j] * xj
        for i in range(lo):                            # partial sums of the entries left out
            x[i] = 0.0
        window[r, 0], window[r, 1] = lo, end
        for e in range(m):
            btg[e, r] = x[nl_dofs[e, 0]] * nl_signs[e, 0] + x[nl_dofs[e, 1]] * nl_signs[e, 1]
    return gt, btg, window


@jit
def add_columns(x: np.ndarray, weight: float, z: np.ndarray, columns: np.ndarray, values: np.ndarray) -> None:
    """x += weight·Σ_c z[:, columns[c]]·values[c] (``z`` in Fortran order)."""
    n = x.size
    for c in range(columns.size):
        col = columns[c]
        f = weight * values[c]
        for i in range(n):
            x[i] += f * z[i, col]


@jit
def add_rows(x: np.ndarray, weight: float, shape: np.ndarray, rows: np.ndarray, lo: int, hi: int) -> None:
    """x += weight·(shape·rows) over [lo, hi), where the rows (4, n) are not zero: a contact
    force's response."""
    s0, s1, s2, s3 = weight * shape[0], weight * shape[1], weight * shape[2], weight * shape[3]
    for i in range(lo, hi):
        x[i] += s0 * rows[0, i] + s1 * rows[1, i] + s2 * rows[2, i] + s3 * rows[3, i]


@jit
def _solve_dense(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, bool]:
    """x with a·x = b by Gaussian elimination with partial pivoting (``a`` and ``b`` are
    overwritten); False where a pivot is zero."""
    n = b.size
    for c in range(n):
        p = c
        big = abs(a[c, c])
        for r in range(c + 1, n):
            if abs(a[r, c]) > big:
                big, p = abs(a[r, c]), r
        if big == 0.0:
            return b, False
        if p != c:
            for j in range(n):
                a[c, j], a[p, j] = a[p, j], a[c, j]
            b[c], b[p] = b[p], b[c]
        for r in range(c + 1, n):
            f = a[r, c] / a[c, c]
            if f != 0.0:
                for j in range(c + 1, n):
                    a[r, j] -= f * a[c, j]
                b[r] -= f * b[c]
    for c in range(n - 1, -1, -1):
        acc = b[c]
        for j in range(c + 1, n):
            acc -= a[c, j] * b[j]
        b[c] = acc / a[c, c]
    return b, True


@jit
def solve_lcp(a: np.ndarray, q: np.ndarray, active: np.ndarray, tol: float, max_block: int,
              max_murty: int) -> tuple[np.ndarray, np.ndarray, int]:
    """:func:`models.lcp.solve_lcp` compiled: block principal pivoting from the guess ``active``,
    then Murty's least-index rule. Returns (z, active, status): status 0 solved, 1 a singular
    block, 2 no convergence. (No default arguments: numba's dispatch of omitted arguments costs
    tens of microseconds a call.)"""
    n = q.size
    act = active.copy()
    big = 1.0
    for i in range(n):
        big = max(big, abs(q[i]))
    scale = -tol * big
    z = np.zeros(n)
    for it in range(max_block + max_murty):
        idx = np.flatnonzero(act)
        k = idx.size
        sub = np.empty((k, k))
        rhs = np.empty(k)
        for r in range(k):
            rhs[r] = -q[idx[r]]
            for c in range(k):
                sub[r, c] = a[idx[r], idx[c]]
        z_idx, ok = _solve_dense(sub, rhs)
        if not ok:
            return z, act, 1
        bad = np.zeros(n, dtype=np.bool_)
        any_bad = False
        for i in range(n):
            if not act[i]:
                w = q[i]
                for c in range(k):
                    w += a[i, idx[c]] * z_idx[c]
                if w < scale:
                    bad[i] = True
                    any_bad = True
        for c in range(k):
            if z_idx[c] < scale:
                bad[idx[c]] = True
                any_bad = True
        if not any_bad:
            for c in range(k):
                z[idx[c]] = max(z_idx[c], 0.0)
            return z, act, 0
        if it < max_block:
            for i in range(n):
                if bad[i]:
                    act[i] = not act[i]
        else:
            for i in range(n):
                if bad[i]:
                    act[i] = not act[i]
                    break
    return z, act, 2


def warm_up() -> None:
    """Compile (or load from the cache) every kernel for the argument types the stepper passes
    (array layouts included: another layout would compile again during a run)."""
    n, kd = 4, 1
    state = np.zeros((3, n))
    diag = np.vstack([np.ones(n), np.zeros(n)])                 # C order, as diagonals() makes it
    unit = np.asfortranarray(np.vstack([np.zeros(n), np.ones(n)]))
    coef = np.zeros((2, 3))
    out = np.zeros(n)
    solve_unit(unit, np.ones(n), kd, out)
    advance(state, out, coef, np.empty((3, n)))
    dofs, signs = np.zeros((1, 2), dtype=np.int64), np.zeros((1, 2))
    vals = np.ones(1)
    offsets(state, out, dofs, signs, vals, vals, np.zeros(3), vals, vals)
    element_forces(out, out, dofs, signs, vals, vals, vals, vals)
    none = np.zeros(0, dtype=np.int64)
    predict(state, coef, diag, 1.0, 1.0, 1.0, kd, none, np.zeros(0), np.zeros(3), vals, dofs, signs, 0.5, none,
            np.zeros(0), unit, np.ones(n), dofs, signs, vals, vals, np.zeros(3), vals, vals)
    add_columns(out, 1.0, np.zeros((n, 2), order="F"), none, np.zeros(0))
    add_rows(out, 1.0, np.zeros(4), np.zeros((4, n)), 0, n)
    influence_rows(unit, np.ones(n), kd, np.array([0, 2]), dofs, signs, 1e-40)
    for matrix in (np.eye(2, order="F"), np.eye(3, order="F")[:2, :2]):   # whole, and a block of one
        solve_lcp(matrix, -np.ones(2), np.zeros(2, dtype=np.bool_), 1e-12, 20, 10_000)
