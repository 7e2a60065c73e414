"""Small linear complementarity problems: find z ≥ 0 with w = q + A z ≥ 0 and zᵀw = 0.

The step of a structure with tension-only droppers and a penalty contact is such a problem, with a
P-matrix A (every principal minor positive), so its solution is unique. :func:`solve_lcp` uses
block principal pivoting from a guessed active set (the previous step's, so that one pass usually
suffices) and falls back to Murty's least-index rule, which terminates for every P-matrix.
"""
from __future__ import annotations

import numpy as np


class LCPError(RuntimeError):
    """The complementarity problem could not be solved (A is not a P-matrix, or it is singular)."""


def solve_lcp(A: np.ndarray, q: np.ndarray, active: np.ndarray | None = None,
              tol: float = 1e-12, max_block: int = 20, max_murty: int = 10_000
              ) -> tuple[np.ndarray, np.ndarray]:
    """Solve the LCP (A, q); ``active`` is a boolean guess of where z > 0.

    Returns (z, active). Residual tolerances are relative to the scale of q.
    """
    n = q.size
    act = np.zeros(n, dtype=bool) if active is None else np.array(active, dtype=bool)
    scale = tol * max(1.0, float(np.max(np.abs(q))) if n else 1.0)
    z = np.zeros(n)
    for it in range(max_block + max_murty):
        z[:] = 0.0
        idx = np.flatnonzero(act)
        if idx.size == 1:                               # the usual case: only the contact is active
            i = int(idx[0])
            if A[i, i] == 0.0:
                raise LCPError("singular complementarity block")
            z[i] = -q[i] / A[i, i]
            w = q + A[:, i] * z[i]
        else:
            if idx.size:
                try:
                    z[idx] = np.linalg.solve(A[np.ix_(idx, idx)], -q[idx])
                except np.linalg.LinAlgError as err:
                    raise LCPError(f"singular complementarity block: {err}") from None
            w = q + A[:, idx] @ z[idx]
        bad_z = act & (z < -scale)
        bad_w = ~act & (w < -scale)
        if not bad_z.any() and not bad_w.any():
            z[~act] = 0.0
            np.maximum(z, 0.0, out=z)
            return z, act
        if it < max_block:
            act = act ^ (bad_z | bad_w)                 # block pivot: flip every violator
        else:
            i = int(np.flatnonzero(bad_z | bad_w)[0])   # Murty: flip the first violator only
            act[i] = not act[i]
    raise LCPError(f"complementarity problem of size {n} did not converge")
