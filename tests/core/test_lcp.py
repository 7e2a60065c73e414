"""The complementarity solver against brute force on random P-matrices, with block pivoting and with
Murty's rule alone, and its errors."""
import itertools

import numpy as np
import pytest

from models.lcp import LCPError, solve_block, solve_lcp


def _p_matrix(rng: np.random.Generator, n: int) -> np.ndarray:
    """Positive definite, not symmetric (SPD plus skew): every principal minor is positive."""
    b = rng.normal(size=(n, n))
    s = rng.normal(size=(n, n))
    return b @ b.T + 0.1 * np.eye(n) + (s - s.T)


def _brute_force(a: np.ndarray, q: np.ndarray) -> np.ndarray:
    n = q.size
    for active in itertools.product([False, True], repeat=n):
        idx = np.flatnonzero(active)
        z = np.zeros(n)
        if idx.size:
            z[idx] = np.linalg.solve(a[np.ix_(idx, idx)], -q[idx])
        w = q + a @ z
        if (z >= -1e-12).all() and (w >= -1e-10).all():
            return z
    raise AssertionError("no solution found")


@pytest.mark.parametrize("max_block", [20, 0])
def test_random_p_matrices_match_brute_force(max_block):
    """max_block = 0 forces Murty's least-index rule from the first pivot on."""
    rng = np.random.default_rng(7)
    for _ in range(60):
        n = int(rng.integers(1, 8))
        a, q = _p_matrix(rng, n), rng.normal(size=n) * 100.0
        guess = rng.random(n) < 0.5
        z, active = solve_lcp(a, q, guess, max_block=max_block)
        w = q + a @ z
        assert (z >= 0).all() and (w >= -1e-9 * np.abs(q).max()).all()
        assert abs(z @ w) < 1e-8 * max(1.0, np.abs(q).max() ** 2)
        assert not (z[~active] != 0).any()                 # zero outside the active set
        np.testing.assert_allclose(z, _brute_force(a, q), atol=1e-9 * np.abs(q).max())


def test_warm_start_from_the_solution_needs_no_pivot():
    rng = np.random.default_rng(3)
    a, q = _p_matrix(rng, 6), rng.normal(size=6)
    z, active = solve_lcp(a, q)
    again, _ = solve_lcp(a, q, active, max_block=0, max_murty=1)   # one pass, no pivot allowed
    np.testing.assert_array_equal(again, z)


def test_singular_blocks_and_non_p_matrices_are_errors():
    with pytest.raises(LCPError, match="singular"):
        solve_block(np.zeros((1, 1)), np.array([-1.0]), np.array([0]))
    with pytest.raises(LCPError, match="singular"):
        solve_block(np.ones((2, 2)), np.array([-1.0, -1.0]), np.array([0, 1]))
    # A = -I is no P-matrix: the problem z >= 0, -1 - z >= 0 has no solution
    with pytest.raises(LCPError):
        solve_lcp(-np.eye(2), np.array([-1.0, -1.0]), max_block=3, max_murty=50)
