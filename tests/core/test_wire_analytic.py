"""A single pinned–pinned tensioned wire (Euler–Bernoulli beam with axial tension) assembled from
:mod:`models.catenary.elements` and :mod:`models.catenary.assembly`, against closed-form results:

* natural frequencies  ω_n² = [EI (nπ/L)⁴ + T (nπ/L)²] / ρA  (sin(nπx/L) is exact for w = w'' = 0),
* static sag under a uniform load (string parabola; beam–string closed form with cosh terms),
* transverse wave speed c = sqrt(T/ρA) of d'Alembert's split pulse, with the time integrator.

DOFs are [w_i, θ_i] per node; w is pinned (DOF -1) at both ends, θ free (zero end moment).
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from models.catenary.assembly import assemble_matrix, assemble_vector
from models.catenary.elements import (
    beam_bending_stiffness,
    beam_geometric_stiffness,
    beam_mass,
    beam_uniform_load,
)
from models.integrators import GeneralizedAlpha, LinearIntegrator

# contact-wire values
EI_CW = 195.0  # N m²
T_CW = 20.0e3  # N
RHO_A_CW = 1.35  # kg/m
G = 9.81


class Wire:
    """Pinned–pinned tensioned beam of length L with n equal elements."""

    def __init__(self, L: float, n: int, EI: float, T: float, rhoA: float):
        self.L, self.n, self.EI, self.T, self.rhoA = L, n, EI, T, rhoA
        self.x = np.linspace(0.0, L, n + 1)
        self.le = np.full(n, L / n)
        full = np.arange(2 * (n + 1))
        fixed = np.zeros(full.size, dtype=bool)
        fixed[[0, 2 * n]] = True  # w at both ends
        self.reduced = np.full(full.size, -1)
        self.reduced[~fixed] = np.arange(int((~fixed).sum()))
        self.ndof = int((~fixed).sum())
        e = np.arange(n)
        self.dofs = self.reduced[np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=1)]
        self.w_dofs = self.reduced[2 * np.arange(n + 1)]  # -1 at the pinned ends
        self.t_dofs = self.reduced[2 * np.arange(n + 1) + 1]
        ke = beam_bending_stiffness(self.le, EI) + beam_geometric_stiffness(self.le, T)
        self.K = assemble_matrix(self.dofs, ke, self.ndof)
        self.M = assemble_matrix(self.dofs, beam_mass(self.le, rhoA), self.ndof)

    def load(self, q: float) -> np.ndarray:
        return assemble_vector(self.dofs, beam_uniform_load(self.le, q), self.ndof)

    def to_dofs(self, w: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Nodal fields → reduced DOF vector (values on pinned DOFs dropped)."""
        out = np.zeros(self.ndof)
        keep = self.w_dofs >= 0
        out[self.w_dofs[keep]] = w[keep]
        out[self.t_dofs] = theta
        return out

    def nodal_w(self, q: np.ndarray) -> np.ndarray:
        w = np.zeros(self.n + 1)
        keep = self.w_dofs >= 0
        w[keep] = q[self.w_dofs[keep]]
        return w


def analytic_omega(modes: np.ndarray, L: float, EI: float, T: float, rhoA: float) -> np.ndarray:
    k = modes * np.pi / L
    return np.sqrt((EI * k**4 + T * k**2) / rhoA)


def fe_omega(wire: Wire, count: int) -> np.ndarray:
    lam = scipy.linalg.eigh(wire.K.toarray(), wire.M.toarray(), eigvals_only=True,
                            subset_by_index=[0, count - 1])
    return np.sqrt(lam)


# --------------------------------------------------------------------------------------------
# (a) natural frequencies
# --------------------------------------------------------------------------------------------

def test_natural_frequencies_contact_wire():
    """First five natural frequencies of a 60 m contact wire (EI = 195 N·m², T = 20 kN,
    ρA = 1.35 kg/m, 120 elements) within 0.5 % of ω_n = sqrt([EI(nπ/L)⁴ + T(nπ/L)²]/ρA)."""
    wire = Wire(60.0, 120, EI_CW, T_CW, RHO_A_CW)
    modes = np.arange(1, 6)
    exact = analytic_omega(modes, wire.L, EI_CW, T_CW, RHO_A_CW)
    fe = fe_omega(wire, 5)
    rel = fe / exact - 1
    print(f"\n[wire frequencies] f_exact = {np.round(exact / (2 * np.pi), 5)} Hz, "
          f"rel. errors = {rel}")
    assert np.all(np.abs(rel) <= 5e-3)


def test_natural_frequencies_converge_from_above():
    """Rayleigh–Ritz property of the conforming cubic Hermite element with consistent mass: on
    nested meshes (n = 8, 16, 32 elements) every FE frequency is >= the exact one and the error
    decreases monotonically under refinement, at the a priori rate h⁴ (within 0.3). A light
    tension T = 200 N on L = 20 m is used so that both stiffness parts matter (EI k²/T grows from
    2 % for mode 1 to 60 % for mode 5)."""
    L, EI, T, rhoA = 20.0, EI_CW, 200.0, RHO_A_CW
    modes = np.arange(1, 6)
    exact = analytic_omega(modes, L, EI, T, rhoA)
    errors = []
    for n in (8, 16, 32):
        rel = fe_omega(Wire(L, n, EI, T, rhoA), 5) / exact - 1
        errors.append(rel)
    errors = np.array(errors)
    print(f"\n[frequency convergence] rel. errors (rows n = 8, 16, 32):\n{errors}")
    assert np.all(errors > -1e-12), "FE frequency below the exact one"
    assert np.all(errors[1:] < errors[:-1]), "error not decreasing under mesh refinement"
    # a priori rate for cubic Hermite elements on a 4th-order problem: eigenvalue (and frequency)
    # error O(h^(2(p+1-m))) = O(h⁴) with p = 3, m = 2; observed on the two finest meshes
    order = np.log2(errors[1] / errors[2])
    print(f"observed convergence order per mode: {order}")
    assert np.all(np.abs(order - 4.0) <= 0.3)


# --------------------------------------------------------------------------------------------
# (b) static sag
# --------------------------------------------------------------------------------------------

def beam_string_sag(x: np.ndarray, L: float, EI: float, T: float, q: float) -> np.ndarray:
    """Exact solution of EI w'''' − T w'' = q with w = w'' = 0 at x = 0, L:
    w = q x(L−x)/(2T) + (q EI/T²) [cosh(λ(x−L/2))/cosh(λL/2) − 1],  λ = sqrt(T/EI)
    (cosh ratio written overflow-free)."""
    lam = np.sqrt(T / EI)
    s = np.abs(x - L / 2)
    ratio = np.exp(lam * (s - L / 2)) * (1 + np.exp(-2 * lam * s)) / (1 + np.exp(-lam * L))
    return q * x * (L - x) / (2 * T) + q * EI / T**2 * (ratio - 1)


def test_static_sag_taut_wire_parabola():
    """Taut wire (EI = 1e-3 N·m², T = 20 kN, L = 60 m, 120 elements) under its self-weight
    q = −ρA·g: nodal sag equals the string parabola w = q·x(L−x)/(2T) within 1 % (max error over
    interior nodes relative to the mid-span sag qL²/(8T) = −0.298 m)."""
    L, n = 60.0, 120
    q = -RHO_A_CW * G
    wire = Wire(L, n, 1e-3, T_CW, RHO_A_CW)
    w = wire.nodal_w(spsolve(wire.K.tocsc(), wire.load(q)))
    exact = q * wire.x * (L - wire.x) / (2 * T_CW)
    mid = q * L**2 / (8 * T_CW)
    rel = np.abs(w[1:-1] - exact[1:-1]).max() / abs(mid)
    print(f"\n[taut wire sag] mid-span {w[n // 2]:.6f} m (exact {mid:.6f}), max rel. error {rel:.2e}")
    assert rel <= 1e-2


def test_static_sag_beam_string_closed_form():
    """Short, lightly tensioned beam (L = 10 m, EI = 195 N·m², T = 200 N, 40 elements) under a
    uniform load: nodal deflection equals the beam–string closed form (see
    :func:`beam_string_sag`) within 0.1 % of the mid-span value. The bending correction
    here is 8EI/(TL²) ≈ 8 % of the string sag, so the test resolves the EI–T coupling, not only
    the parabola."""
    L, n, EI, T = 10.0, 40, EI_CW, 200.0
    q = -RHO_A_CW * G
    wire = Wire(L, n, EI, T, RHO_A_CW)
    w = wire.nodal_w(spsolve(wire.K.tocsc(), wire.load(q)))
    exact = beam_string_sag(wire.x, L, EI, T, q)
    string = q * wire.x * (L - wire.x) / (2 * T)
    rel = np.abs(w - exact).max() / abs(exact[n // 2])
    bending_effect = abs(string[n // 2] - exact[n // 2]) / abs(exact[n // 2])
    print(f"\n[beam-string sag] max rel. error {rel:.2e} (bending effect {bending_effect:.3f})")
    assert bending_effect > 0.05  # the case really is not a string
    assert rel <= 1e-3


# --------------------------------------------------------------------------------------------
# (c) wave speed
# --------------------------------------------------------------------------------------------

def _peak(x: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """Position and height of the maximum of nodal samples, refined by a 3-point parabola."""
    i = int(np.argmax(w))
    y0, y1, y2 = w[i - 1], w[i], w[i + 1]
    d = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    h = x[1] - x[0]
    return x[i] + d * h, y1 - 0.25 * (y0 - y2) * d


def test_wave_speed_of_split_pulse():
    """d'Alembert: a Gaussian bump w0 = A exp(−(x−x0)²/(2σ²)) (σ = 2 m) released from rest in the
    middle of a 400 m contact wire (0.5 m elements, T = 20 kN, ρA = 1.35 kg/m, EI = 195 N·m²)
    splits into two half pulses travelling at c = sqrt(T/ρA) = 121.7 m/s. Integrated with
    undamped Newmark average acceleration, dt = 0.5 ms. The right-going peak is tracked at
    t = 0.1 s and 0.25 s: speed within 2 % of c, height within 2 % of A/2, and the left pulse
    is the mirror image of the right one (1e-6). Expected deviation: bending makes the wire
    dispersive, ω² = c²k² + (EI/ρA)k⁴, so the peak moves at the group velocity
    ≈ c·(1 + 1.5·(EI/T)·k²) ≈ c·(1 + 0.4 %) for k ~ 1/σ."""
    L, h = 400.0, 0.5
    n = int(round(L / h))
    wire = Wire(L, n, EI_CW, T_CW, RHO_A_CW)
    x0, sigma, A = L / 2, 2.0, 0.01
    w0 = A * np.exp(-0.5 * ((wire.x - x0) / sigma) ** 2)
    theta0 = -(wire.x - x0) / sigma**2 * w0
    dt = 5e-4
    integ = LinearIntegrator(wire.M, sp.csr_matrix((wire.ndof, wire.ndof)), wire.K, dt,
                             GeneralizedAlpha.newmark())
    integ.set_state(wire.to_dofs(w0, theta0), np.zeros(wire.ndof))
    c = np.sqrt(T_CW / RHO_A_CW)
    right = wire.x > x0
    left = wire.x < x0
    records = []
    for n_steps in (200, 500):
        while integ.step_index < n_steps:
            integ.step()
        w = wire.nodal_w(integ.x)
        pr, hr = _peak(wire.x[right], w[right])
        pl, hl = _peak(wire.x[left], w[left])
        records.append((integ.time, pr, hr, pl, hl))
    (t1, p1, h1, l1, _), (t2, p2, h2, l2, hl2) = records
    speed = (p2 - p1) / (t2 - t1)
    print(f"\n[wave speed] c_measured = {speed:.3f} m/s, sqrt(T/rhoA) = {c:.3f} m/s, "
          f"rel. error {speed / c - 1:.2e}; peak heights/A = {h1 / A:.4f}, {h2 / A:.4f}; "
          f"peak at t={t2:.2f}s: x-x0 = {p2 - x0:.3f} m (c·t = {c * t2:.3f} m)")
    assert speed == pytest.approx(c, rel=2e-2)
    assert h1 == pytest.approx(A / 2, rel=2e-2) and h2 == pytest.approx(A / 2, rel=2e-2)
    assert (x0 - l2) == pytest.approx(p2 - x0, rel=1e-6) and hl2 == pytest.approx(h2, rel=1e-6)


# --------------------------------------------------------------------------------------------
# (d) Rayleigh damping fitted to two measured modal damping ratios
# --------------------------------------------------------------------------------------------

def _damped_ratios(wire: Wire, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undamped frequency ω (rad/s) and damping ratio ζ = −Re λ/|λ| of every mode of the damped
    wire, from the eigenvalues λ of its first-order form, in order of |λ|."""
    n = wire.ndof
    M, K = wire.M.toarray(), wire.K.toarray()
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = scipy.linalg.eigvals(a)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(np.abs(lam))]
    return np.abs(lam), -lam.real / np.abs(lam)


def test_rayleigh_fitted_to_two_modes_gives_their_damping():
    """α, β fitted to ζ1 = 2 % at the first mode (≈ 1.0 Hz) and ζ2 = 3 % at the 20th (≈ 20 Hz)
    of a 60 m contact wire: the eigenvalues of the damped system show exactly those ratios
    (to 1e-9), the modes between less, those outside more, as ζ(ω) = α/(2ω) + βω/2."""
    from models.catenary.params import DampingParams, rayleigh_ratio
    wire = Wire(60.0, 120, EI_CW, T_CW, RHO_A_CW)
    f = fe_omega(wire, 30) / (2 * np.pi)
    d = DampingParams(modal_ratios=(0.02, 0.03), modal_frequencies=(f[0], f[19]))
    C = d.alpha * wire.M.toarray() + d.beta * wire.K.toarray()
    omega, zeta = _damped_ratios(wire, C)
    print(f"\n[fitted Rayleigh] f1 = {f[0]:.4f} Hz, f2 = {f[19]:.4f} Hz: alpha = {d.alpha:.5g} 1/s, "
          f"beta = {d.beta:.5g} s; zeta = {zeta[0]:.6f}, {zeta[19]:.6f}; mode 10: {zeta[9]:.5f}")
    assert zeta[0] == pytest.approx(0.02, abs=1e-9)
    assert zeta[19] == pytest.approx(0.03, abs=1e-9)
    assert np.allclose(zeta[:30], [rayleigh_ratio(d.alpha, d.beta, w / (2 * np.pi)) for w in omega[:30]],
                       atol=1e-9, rtol=0)
    assert zeta[1:19].max() < 0.03 and zeta[25] > 0.03


def test_free_decay_shows_the_fitted_damping():
    """A 60 m contact wire released from rest in its first mode, C fitted to ζ = 2 % at the first
    mode and 2 % at 20 Hz, integrated with undamped Newmark (dt = 1 ms): the logarithmic decrement
    of the mid-span displacement over ten periods gives ζ within 2 % of 0.02."""
    from models.catenary.params import DampingParams
    wire = Wire(60.0, 120, EI_CW, T_CW, RHO_A_CW)
    k, m = wire.K.toarray(), wire.M.toarray()
    lam, vecs = scipy.linalg.eigh(k, m, subset_by_index=[0, 0])
    f1 = float(np.sqrt(lam[0]) / (2 * np.pi))
    d = DampingParams(modal_ratios=(0.02, 0.02), modal_frequencies=(f1, 20.0))
    integ = LinearIntegrator(wire.M, (d.alpha * wire.M + d.beta * wire.K).tocsr(), wire.K, 1e-3,
                             GeneralizedAlpha.newmark())
    integ.set_state(vecs[:, 0], np.zeros(wire.ndof))
    mid = wire.w_dofs[wire.n // 2]
    history = [integ.x[mid]]
    while integ.time < 10.5 / f1:
        integ.step()
        history.append(integ.x[mid])
    w = np.array(history)
    peaks = [i for i in range(1, w.size - 1) if w[i] > w[i - 1] and w[i] >= w[i + 1] and w[i] > 0]
    cycles = len(peaks) - 1
    delta = np.log(w[peaks[0]] / w[peaks[-1]]) / cycles
    zeta = delta / np.sqrt(4 * np.pi**2 + delta**2)
    print(f"\n[free decay] f1 = {f1:.4f} Hz, {cycles} cycles: zeta = {zeta:.5f}")
    assert cycles >= 9
    assert zeta == pytest.approx(0.02, rel=2e-2)
