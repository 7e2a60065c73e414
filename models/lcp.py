"""Small linear complementarity problems: find z ≥ 0 with w = q + A z ≥ 0 and zᵀw = 0.

The step of a structure with tension-only droppers and a penalty contact is such a problem, with a
P-matrix A (every principal minor positive), so its solution is unique. :func:`solve_lcp` uses
block principal pivoting from a guessed active set (the previous step's, so that one pass usually
suffices) and falls back to Murty's least-index rule, which terminates for every P-matrix.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

_gesv = lapack.get_lapack_funcs("gesv", dtype=np.float64)
#: the residual tolerance (relative to the scale of q), and the block-pivoting and Murty passes
LCP_TOLERANCE, LCP_BLOCK_PIVOTS, LCP_MURTY_PIVOTS = 1e-12, 20, 10_000


class LCPError(RuntimeError):
    """The complementarity problem could not be solved (A is not a P-matrix, or it is singular)."""


def solve_lcp(A: np.ndarray, q: np.ndarray, active: np.ndarray | None = None,
              tol: float = LCP_TOLERANCE, max_block: int = LCP_BLOCK_PIVOTS, max_murty: int = LCP_MURTY_PIVOTS
              ) -> tuple[np.ndarray, np.ndarray]:
    """Solve the LCP (A, q); ``active`` is a boolean guess of where z > 0.

    Returns (z, active). Residual tolerances are relative to the scale of q.
    """
    n = q.size
    act = np.zeros(n, dtype=bool) if active is None else np.array(active, dtype=bool)
    scale = -tol * max(1.0, float(np.abs(q).max()) if n else 1.0)
    for it in range(max_block + max_murty):
        idx = np.flatnonzero(act)
        z_idx = solve_block(A, q, idx)
        w = q + A[:, idx] @ z_idx if idx.size else q
        bad = (w < scale) & ~act
        bad[idx] = z_idx < scale
        if not bad.any():
            z = np.zeros(n)
            z[idx] = np.maximum(z_idx, 0.0)
            return z, act
        if it < max_block:
            act ^= bad                                  # block pivot: flip every violator
        else:
            i = int(np.argmax(bad))                     # Murty: flip the first violator only
            act[i] = not act[i]
    raise LCPError(f"complementarity problem of size {n} did not converge")


def solve_linear(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a·x = b for a small dense matrix (LAPACK dgesv, no checks: the caller's matrix is a
    principal block of a P-matrix, hence non-singular)."""
    return _gesv(a, b)[2]


def solve_block(A: np.ndarray, q: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """z_idx with A[idx, idx]·z_idx = −q[idx]: the candidate solution of the active set ``idx``."""
    if idx.size == 0:
        return np.zeros(0)
    if idx.size == 1:
        a = A[idx[0], idx[0]]
        if a == 0.0:
            raise LCPError("singular complementarity block")
        return -q[idx] / a
    sub = A.take(idx, axis=0).take(idx, axis=1)
    _, _, z, info = _gesv(sub, -q[idx])
    if info != 0:
        raise LCPError(f"singular complementarity block (dgesv info {info})")
    return z
