"""Element matrices of :mod:`models.catenary.elements` against their analytic properties.

Checked: symmetry, positive (semi-)definiteness, the exact rigid-body (zero-energy) modes of each
stiffness, total mass, the Hermite shape functions, and -- as an independent cross-check of every
tabulated coefficient -- the defining integrals of the cubic Hermite field evaluated by 4-point
Gauss-Legendre quadrature (exact for the polynomial degrees involved, <= 6).

Element properties are deliberately varied over a wide range (short/long elements, light/heavy
wires) so that a wrong power of the length in one entry cannot hide.
"""
from __future__ import annotations

import numpy as np
import pytest

from models.catenary.assembly import assemble_vector
from models.catenary.elements import (
    bar_mass,
    bar_stiffness,
    beam_bending_stiffness,
    beam_geometric_stiffness,
    beam_mass,
    beam_uniform_load,
    frame_matrices,
    hermite,
)

LENGTH = np.array([0.25, 1.0, 3.0, 8.5])  # m
EI = np.array([195.0, 1.0e3, 50.0, 2.0e4])  # N m^2
TENSION = np.array([2.0e4, 1.5e4, 100.0, 3.0e4])  # N
RHO_A = np.array([1.35, 1.07, 0.5, 2.0])  # kg/m
EA = np.array([1.2e7, 2.0e7, 5.0e6, 1.0e8])  # N

# Relative tolerances: round-off on matrices with O(1..1e4) entries is ~1e-16 relative.
SYM_RTOL = 1e-14
NULL_RTOL = 1e-12  # ||K r|| <= NULL_RTOL * ||K|| * ||r|| for a zero-energy mode r
ZERO_EIG_RTOL = 1e-10  # eigenvalue counted as zero if |lambda| <= ZERO_EIG_RTOL * lambda_max
INTEGRAL_RTOL = 1e-12  # quadrature vs tabulated matrix, relative to max |entry|

GAUSS_XI, GAUSS_W = np.polynomial.legendre.leggauss(4)
GAUSS_XI, GAUSS_W = 0.5 * (GAUSS_XI + 1.0), 0.5 * GAUSS_W  # on [0, 1]


def _beam_rigid_modes(l: float) -> dict[str, np.ndarray]:
    """Rigid translation w = 1 and rigid rotation w = x - l/2 (theta = 1) in [w1, t1, w2, t2]."""
    return {"translation": np.array([1.0, 0.0, 1.0, 0.0]),
            "rotation": np.array([-l / 2, 1.0, l / 2, 1.0])}


def _frame_rigid_modes(l: float) -> dict[str, np.ndarray]:
    """Planar rigid motions in local frame DOFs [a1, t1, th1, a2, t2, th2]."""
    return {"axial translation": np.array([1.0, 0, 0, 1.0, 0, 0]),
            "transverse translation": np.array([0, 1.0, 0, 0, 1.0, 0]),
            "rotation about node 1": np.array([0, 0, 1.0, 0, l, 1.0])}


def _n_zero_eigs(k: np.ndarray) -> int:
    lam = np.linalg.eigvalsh(k)
    return int(np.sum(np.abs(lam) <= ZERO_EIG_RTOL * np.abs(lam).max()))


def _hermite_d2(xi: float, l: float) -> np.ndarray:
    """Analytic second derivatives d²N/dx² of the cubic Hermite functions (independent of the package)."""
    return np.array([(-6 + 12 * xi) / l**2, (-4 + 6 * xi) / l, (6 - 12 * xi) / l**2, (6 * xi - 2) / l])


ALL_MATRICES = {
    "beam_bending": lambda: beam_bending_stiffness(LENGTH, EI),
    "beam_geometric": lambda: beam_geometric_stiffness(LENGTH, TENSION),
    "beam_mass": lambda: beam_mass(LENGTH, RHO_A),
    "bar_stiffness": lambda: bar_stiffness(LENGTH, EA / LENGTH),
    "bar_mass": lambda: bar_mass(LENGTH, RHO_A),
    "frame_K": lambda: frame_matrices(LENGTH, EA, EI, TENSION, RHO_A)[0],
    "frame_M": lambda: frame_matrices(LENGTH, EA, EI, TENSION, RHO_A)[1],
}


# --------------------------------------------------------------------------------------------
# symmetry and definiteness
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(ALL_MATRICES))
def test_element_matrices_symmetric(name):
    """K = Kᵀ (and M = Mᵀ) for every element: they derive from quadratic energies."""
    mats = ALL_MATRICES[name]()
    assert mats.shape[0] == LENGTH.size
    for m in mats:
        err = np.abs(m - m.T).max() / np.abs(m).max()
        assert err <= SYM_RTOL, f"{name}: asymmetry {err:.2e}"


@pytest.mark.parametrize("name", ["beam_bending", "beam_geometric", "bar_stiffness", "frame_K"])
def test_stiffness_positive_semidefinite(name):
    """Strain energy ½qᵀKq >= 0 for every q: smallest eigenvalue >= -1e-10·λmax."""
    for k in ALL_MATRICES[name]():
        lam = np.linalg.eigvalsh(k)
        assert lam.min() >= -ZERO_EIG_RTOL * lam.max(), f"{name}: eigenvalues {lam}"


@pytest.mark.parametrize("name", ["beam_mass", "bar_mass", "frame_M"])
def test_mass_positive_definite(name):
    """Kinetic energy ½q̇ᵀMq̇ > 0 for q̇ != 0: all eigenvalues of M strictly positive. Threshold
    λmin > 1e-8·λmax: a singular matrix would give |λmin| ~ 1e-16·λmax, while the smallest genuine
    ratio here is ~6e-5 (l = 0.25 m; the θ-entries of the beam mass scale with l²)."""
    for m in ALL_MATRICES[name]():
        lam = np.linalg.eigvalsh(m)
        assert lam.min() > 1e-8 * lam.max(), f"{name}: eigenvalues {lam}"


# --------------------------------------------------------------------------------------------
# rigid-body modes
# --------------------------------------------------------------------------------------------

def test_beam_bending_rigid_modes():
    """EI∫w''² dx vanishes exactly for w linear: rigid translation [1,0,1,0] and rigid rotation
    w = x - l/2, θ = 1 are in the null space, and there are exactly 2 zero eigenvalues (rank 2)."""
    for l, k in zip(LENGTH, beam_bending_stiffness(LENGTH, EI)):
        for label, r in _beam_rigid_modes(l).items():
            rel = np.linalg.norm(k @ r) / (np.linalg.norm(k) * np.linalg.norm(r))
            assert rel <= NULL_RTOL, f"l={l}: {label} has residual {rel:.2e}"
        assert _n_zero_eigs(k) == 2


def test_beam_geometric_stiffness_translation_free_rotation_resisted():
    """T∫w'² dx: a rigid translation costs nothing (K r = 0, exactly one zero eigenvalue), but a
    tensioned string resists a rigid rotation θ: rᵀ K r = T·θ²·l exactly (w' = θ over length l),
    for the rotation about node 1 as well as about the mid-point."""
    for l, t, k in zip(LENGTH, TENSION, beam_geometric_stiffness(LENGTH, TENSION)):
        r = _beam_rigid_modes(l)["translation"]
        assert np.linalg.norm(k @ r) <= NULL_RTOL * np.linalg.norm(k) * np.linalg.norm(r)
        assert _n_zero_eigs(k) == 1
        theta = 0.01
        for rot in (theta * np.array([0.0, 1.0, l, 1.0]), theta * _beam_rigid_modes(l)["rotation"]):
            energy = rot @ k @ rot
            assert energy == pytest.approx(t * theta**2 * l, rel=1e-12)


def test_bar_stiffness_single_rigid_mode():
    """Bar k[[1,-1],[-1,1]]: the translation [1,1] is the only zero mode; the other eigenvalue is 2k."""
    k_axial = EA / LENGTH
    for ka, k in zip(k_axial, bar_stiffness(LENGTH, k_axial)):
        assert np.abs(k @ np.ones(2)).max() <= NULL_RTOL * ka
        lam = np.linalg.eigvalsh(k)
        assert _n_zero_eigs(k) == 1
        assert lam.max() == pytest.approx(2 * ka, rel=1e-14)


def test_frame_stiffness_three_rigid_modes_without_tension():
    """A planar frame element with T = 0 has exactly three rigid-body modes: axial and transverse
    translation and the rotation (t = φx, θ = φ); all are annihilated by K and no others exist."""
    K, _ = frame_matrices(LENGTH, EA, EI, 0.0, RHO_A)
    for l, k in zip(LENGTH, K):
        for label, r in _frame_rigid_modes(l).items():
            rel = np.linalg.norm(k @ r) / (np.linalg.norm(k) * np.linalg.norm(r))
            assert rel <= NULL_RTOL, f"l={l}: {label} has residual {rel:.2e}"
        assert _n_zero_eigs(k) == 3


def test_frame_stiffness_with_tension_resists_rotation_only():
    """With T > 0 both translations remain free (2 zero eigenvalues) while the rigid rotation by φ
    stores the string energy rᵀKr = T φ² l (bending and axial parts give nothing)."""
    K, _ = frame_matrices(LENGTH, EA, EI, TENSION, RHO_A)
    for l, t, k in zip(LENGTH, TENSION, K):
        modes = _frame_rigid_modes(l)
        for label in ("axial translation", "transverse translation"):
            r = modes[label]
            assert np.linalg.norm(k @ r) <= NULL_RTOL * np.linalg.norm(k) * np.linalg.norm(r)
        assert _n_zero_eigs(k) == 2
        phi = 1e-3
        r = phi * modes["rotation about node 1"]
        assert r @ k @ r == pytest.approx(t * phi**2 * l, rel=1e-10)


def test_frame_blocks_match_bar_and_beam():
    """The frame element is the bar on DOFs [a1, a2] plus the tensioned beam on [t1, θ1, t2, θ2],
    with no axial–transverse coupling (all cross entries exactly zero)."""
    K, M = frame_matrices(LENGTH, EA, EI, TENSION, RHO_A)
    ax, bd = [0, 3], [1, 2, 4, 5]
    kb = beam_bending_stiffness(LENGTH, EI) + beam_geometric_stiffness(LENGTH, TENSION)
    np.testing.assert_allclose(K[:, ax][:, :, ax], bar_stiffness(LENGTH, EA / LENGTH), rtol=1e-15)
    np.testing.assert_allclose(K[:, bd][:, :, bd], kb, rtol=1e-15)
    np.testing.assert_allclose(M[:, ax][:, :, ax], bar_mass(LENGTH, RHO_A), rtol=1e-15)
    np.testing.assert_allclose(M[:, bd][:, :, bd], beam_mass(LENGTH, RHO_A), rtol=1e-15)
    assert np.all(K[:, ax][:, :, bd] == 0) and np.all(M[:, ax][:, :, bd] == 0)


# --------------------------------------------------------------------------------------------
# mass
# --------------------------------------------------------------------------------------------

def test_masses_integrate_to_total_mass():
    """A rigid translation r (unit velocity) has kinetic energy ½ρA·l: rᵀMr = ρA·l for the beam
    mass, the bar mass, and both translations of the frame mass; the beam mass row sums over the
    w DOFs give the same total."""
    total = RHO_A * LENGTH
    _, Mf = frame_matrices(LENGTH, EA, EI, TENSION, RHO_A)
    r_beam, r_bar = np.array([1.0, 0, 1.0, 0]), np.ones(2)
    for i, (mb, ma, mf) in enumerate(zip(beam_mass(LENGTH, RHO_A), bar_mass(LENGTH, RHO_A), Mf)):
        assert r_beam @ mb @ r_beam == pytest.approx(total[i], rel=1e-14)
        assert r_bar @ ma @ r_bar == pytest.approx(total[i], rel=1e-14)
        for r in list(_frame_rigid_modes(LENGTH[i]).values())[:2]:
            assert r @ mf @ r == pytest.approx(total[i], rel=1e-14)


# --------------------------------------------------------------------------------------------
# Hermite shape functions
# --------------------------------------------------------------------------------------------

XI = np.linspace(0.0, 1.0, 21)


@pytest.mark.parametrize("l", [0.4, 1.0, 7.5])
def test_hermite_kronecker_and_partition_of_unity(l):
    """N1 + N3 = 1 and N·[1,0,1,0] = 1, dN·[1,0,1,0] = 0 everywhere (rigid translation), N·[0,1,l,1] = x
    (linear field reproduced); at the nodes the functions are Kronecker: N(0) = e1, N(1) = e3,
    dN/dx(0) = e2, dN/dx(1) = e4."""
    for xi in XI:
        n, dn = hermite(xi, l)
        assert n[0] + n[2] == pytest.approx(1.0, abs=1e-14)
        assert dn @ np.array([1.0, 0, 1.0, 0]) == pytest.approx(0.0, abs=1e-13 / l)
        assert n @ np.array([0.0, 1.0, l, 1.0]) == pytest.approx(xi * l, abs=1e-13 * l)
    n0, dn0 = hermite(0.0, l)
    n1, dn1 = hermite(1.0, l)
    np.testing.assert_allclose(n0, [1, 0, 0, 0], atol=1e-14 * l)
    np.testing.assert_allclose(n1, [0, 0, 1, 0], atol=1e-14 * l)
    np.testing.assert_allclose(dn0, [0, 1, 0, 0], atol=1e-14 / l)
    np.testing.assert_allclose(dn1, [0, 0, 0, 1], atol=1e-14 / l)


@pytest.mark.parametrize("l", [0.4, 1.0, 7.5])
def test_hermite_interpolates_cubic_exactly(l):
    """Any cubic w(x) = c0 + c1 x + c2 x² + c3 x³ is reproduced exactly (value and slope) from its
    nodal values and slopes q = [w(0), w'(0), w(l), w'(l)]."""
    c = np.array([0.3, -1.2, 0.7, 0.45])
    w = lambda x: c[0] + c[1] * x + c[2] * x**2 + c[3] * x**3
    dw = lambda x: c[1] + 2 * c[2] * x + 3 * c[3] * x**2
    q = np.array([w(0.0), dw(0.0), w(l), dw(l)])
    scale_w = np.abs(c) @ np.array([1, l, l**2, l**3])
    scale_dw = np.abs(c[1:]) @ np.array([1, 2 * l, 3 * l**2])
    for xi in XI:
        n, dn = hermite(xi, l)
        assert n @ q == pytest.approx(w(xi * l), abs=1e-13 * scale_w)
        assert dn @ q == pytest.approx(dw(xi * l), abs=1e-13 * scale_dw)


@pytest.mark.parametrize("l", [0.4, 1.0, 7.5])
def test_hermite_derivative_matches_finite_difference(l):
    """dN/dx equals the central difference [N(ξ+h) - N(ξ-h)]/(2hl). For cubics the truncation
    error is exactly h²·N'''(ξ)/(6l) <= h²·max(2/l, 1) (h = 1e-5), round-off ~1e-11·max(1, 1/l):
    tolerance 1e-8·max(1, 1/l) absolute (the w-entries of dN scale as 1/l, the θ-entries as 1)."""
    h = 1e-5
    for xi in np.linspace(0.05, 0.95, 10):
        fd = (hermite(xi + h, l)[0] - hermite(xi - h, l)[0]) / (2 * h * l)
        dn = hermite(xi, l)[1]
        np.testing.assert_allclose(dn, fd, rtol=0, atol=1e-8 * max(1.0, 1.0 / l))


# --------------------------------------------------------------------------------------------
# tabulated matrices = defining integrals of the Hermite field (Gauss quadrature, exact here)
# --------------------------------------------------------------------------------------------

def _integrate(f, l):
    return l * sum(w * f(xi) for xi, w in zip(GAUSS_XI, GAUSS_W))


def test_matrices_equal_hermite_integrals():
    """M = ρA∫NᵀN dx, K_T = T∫N'ᵀN' dx, K_b = EI∫N''ᵀN'' dx, f = q∫Nᵀ dx over the element, with N
    from :func:`hermite` (N'' analytic). 4-point Gauss integrates the degree <= 6 integrands exactly,
    so agreement is to round-off (1e-12 of the largest entry)."""
    q = -13.2
    kb_all, kg_all = beam_bending_stiffness(LENGTH, EI), beam_geometric_stiffness(LENGTH, TENSION)
    m_all, f_all = beam_mass(LENGTH, RHO_A), beam_uniform_load(LENGTH, q)
    for i, l in enumerate(LENGTH):
        m_ref = RHO_A[i] * _integrate(lambda xi: np.outer(*[hermite(xi, l)[0]] * 2), l)
        kg_ref = TENSION[i] * _integrate(lambda xi: np.outer(*[hermite(xi, l)[1]] * 2), l)
        kb_ref = EI[i] * _integrate(lambda xi: np.outer(*[_hermite_d2(xi, l)] * 2), l)
        f_ref = q * _integrate(lambda xi: hermite(xi, l)[0], l)
        for got, ref, label in ((m_all[i], m_ref, "mass"), (kg_all[i], kg_ref, "geometric"),
                                (kb_all[i], kb_ref, "bending"), (f_all[i], f_ref, "load")):
            err = np.abs(got - ref).max() / np.abs(ref).max()
            assert err <= INTEGRAL_RTOL, f"l={l}: {label} differs from integral by {err:.2e}"


# --------------------------------------------------------------------------------------------
# loads and vectorization
# --------------------------------------------------------------------------------------------

def test_uniform_load_sums_to_total():
    """Consistent load of q over l: forces f_w1 + f_w2 = q·l, end moments ±q·l²/12 cancel; assembled
    over a non-uniform mesh of total length L the w entries sum to q·L and an interior rotation
    entry is q(l_right² − l_left²)/12 (the end-moment difference of its two elements)."""
    q = 13.24
    f = beam_uniform_load(LENGTH, q)
    assert f.shape == (LENGTH.size, 4)
    np.testing.assert_allclose(f[:, 0] + f[:, 2], q * LENGTH, rtol=1e-14)
    np.testing.assert_allclose(f[:, 1], q * LENGTH**2 / 12, rtol=1e-14)
    np.testing.assert_allclose(f[:, 1] + f[:, 3], 0.0, atol=1e-14 * q * LENGTH.max() ** 2)
    ne = LENGTH.size
    dofs = np.stack([2 * np.arange(ne), 2 * np.arange(ne) + 1, 2 * np.arange(ne) + 2,
                     2 * np.arange(ne) + 3], axis=1)
    F = assemble_vector(dofs, f, 2 * (ne + 1))
    assert F[0::2].sum() == pytest.approx(q * LENGTH.sum(), rel=1e-14)
    # interior rotation entries: q(l_right² - l_left²)/12 (zero only for equal neighbours)
    np.testing.assert_allclose(F[3:-2:2], q * (LENGTH[1:] ** 2 - LENGTH[:-1] ** 2) / 12, rtol=1e-12)
    assert F[1] == pytest.approx(q * LENGTH[0] ** 2 / 12) and F[-1] == pytest.approx(-q * LENGTH[-1] ** 2 / 12)


def test_vectorized_equals_scalar_calls():
    """Stacked (n,k,k) output: row i of the array call equals the scalar call with element i's
    properties (broadcasting a scalar property over the lengths is allowed)."""
    K, M = frame_matrices(LENGTH, EA, EI, TENSION, 1.35)
    for i in range(LENGTH.size):
        ki, mi = frame_matrices(LENGTH[i], EA[i], EI[i], TENSION[i], 1.35)
        assert ki.shape == (1, 6, 6)
        np.testing.assert_array_equal(K[i], ki[0])
        np.testing.assert_array_equal(M[i], mi[0])
        np.testing.assert_array_equal(beam_mass(LENGTH, 1.35)[i], beam_mass(LENGTH[i], 1.35)[0])
