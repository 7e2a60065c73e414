"""Time integration (:mod:`models.integrators`) against analytic properties of the generalized-α
family (Chung & Hulbert 1993):

* average-acceleration Newmark conserves ½vᵀMv + ½xᵀKx exactly for undamped free linear motion,
* Newmark and generalized-α are second-order accurate (observed log–log slope of the error),
  including damping and a time-dependent load (manufactured solution),
* the Chung–Hulbert parameters from ρ∞, and rejection of ρ∞ outside [0, 1],
* the high-frequency spectral radius: ρ∞ for generalized-α, 1 for Newmark.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp

from models.catenary.assembly import assemble_matrix
from models.catenary.elements import beam_bending_stiffness, beam_geometric_stiffness, beam_mass
from models.integrators import GeneralizedAlpha, LinearIntegrator

SCHEMES = {
    "newmark": GeneralizedAlpha.newmark(),
    "galpha_0.9": GeneralizedAlpha.from_rho_inf(0.9),
    "galpha_0.5": GeneralizedAlpha.from_rho_inf(0.5),
    "galpha_0.0": GeneralizedAlpha.from_rho_inf(0.0),
}


def _wire(n: int = 40, L: float = 60.0, EI: float = 195.0, T: float = 20e3, rhoA: float = 1.35):
    """Pinned–pinned contact wire, DOFs [w_i, θ_i] with w pinned at both ends: (M, K)."""
    le = np.full(n, L / n)
    reduced = np.full(2 * (n + 1), -1)
    free = np.ones(2 * (n + 1), dtype=bool)
    free[[0, 2 * n]] = False
    reduced[free] = np.arange(free.sum())
    e = np.arange(n)
    dofs = reduced[np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=1)]
    ndof = int(free.sum())
    K = assemble_matrix(dofs, beam_bending_stiffness(le, EI) + beam_geometric_stiffness(le, T), ndof)
    M = assemble_matrix(dofs, beam_mass(le, rhoA), ndof)
    return M, K


def _random_spd(n: int, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    A = rng.standard_normal((n, n))
    return scale * (A @ A.T + n * np.eye(n))


def _slope(dts, errors) -> float:
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0])


# --------------------------------------------------------------------------------------------
# (a) energy conservation
# --------------------------------------------------------------------------------------------

def _energy_history(M, K, x0, v0, dt, steps, scheme):
    n = M.shape[0]
    integ = LinearIntegrator(M, sp.csr_matrix((n, n)), K, dt, scheme)
    integ.set_state(x0, v0)
    energies = [integ.energy()]
    for _ in range(steps):
        integ.step()
        energies.append(integ.energy())
    return np.array(energies), integ


def _random_state(n, rng):
    return rng.standard_normal(n) * 1e-2, rng.standard_normal(n) * 1e-1


@pytest.mark.parametrize("system, dt", [("wire40", 1e-3), ("wire40", 2e-2),
                                        ("random_spd", 2e-2), ("random_spd", 1.0)])
def test_newmark_conserves_energy(system, dt):
    """Trapezoidal rule (β = 1/4, γ = 1/2), C = 0, f = 0: E_n = ½vₙᵀMvₙ + ½xₙᵀKxₙ is an exact
    invariant of the discrete map, for every ω·dt. Checked over 600 steps from a random state
    (which excites every mode): max |E_n/E_0 − 1| <= 1e-10. Systems: 40-element contact wire
    (ω = 6.4 … 590 rad/s; dt = 1 ms gives ω·dt <= 0.6, dt = 20 ms makes most modes stiff,
    ω·dt up to 12) and a random SPD 30-DOF pair (ω = 3.9 … 13.4 rad/s; dt = 0.02 s and 1 s).
    To show the motion is not trivial the displacement must change by O(‖x0‖)."""
    rng = np.random.default_rng(42)
    if system == "wire40":
        M, K = _wire()
    else:
        M, K = _random_spd(30, rng), _random_spd(30, rng, scale=50.0)
    x0, v0 = _random_state(M.shape[0], rng)
    energies, integ = _energy_history(M, K, x0, v0, dt, 600, GeneralizedAlpha.newmark())
    drift = np.abs(energies / energies[0] - 1).max()
    print(f"\n[energy {system} dt={dt}] max relative energy drift over 600 steps: {drift:.2e}")
    assert drift <= 1e-10
    assert np.linalg.norm(integ.x - x0) > 0.1 * np.linalg.norm(x0)


def test_generalized_alpha_dissipates_energy_of_stiff_modes():
    """Contrast to the conservation test (same wire, random state, dt = 20 ms, 600 steps):
    generalized-α with ρ∞ = 0.9 removes the energy of modes with ω·dt ≫ 1 (amplification <= ~0.9 per
    step, i.e. <= 0.9^600 over the run). The premise is verified by a modal decomposition: modes with
    ω·dt > 3 hold more than half of E_0, so less than half of E_0 may remain."""
    rng = np.random.default_rng(42)
    M, K = _wire()
    dt = 2e-2
    x0, v0 = _random_state(M.shape[0], rng)
    lam, phi = scipy.linalg.eigh(K.toarray(), M.toarray())  # phiᵀ M phi = I
    qx, qv = phi.T @ (M @ x0), phi.T @ (M @ v0)
    modal_energy = 0.5 * (qv**2 + lam * qx**2)
    stiff_share = modal_energy[np.sqrt(lam) * dt > 3].sum() / modal_energy.sum()
    energies, _ = _energy_history(M, K, x0, v0, dt, 600, GeneralizedAlpha.from_rho_inf(0.9))
    print(f"\n[energy galpha 0.9] share of E_0 in modes with omega*dt > 3: {stiff_share:.3f}, "
          f"E_600/E_0 = {energies[-1] / energies[0]:.3e}")
    assert stiff_share > 0.5
    assert energies[-1] < 0.5 * energies[0]


# --------------------------------------------------------------------------------------------
# (b) observed order of accuracy
# --------------------------------------------------------------------------------------------

DTS = 0.02 / 2.0 ** np.arange(4)  # dt, dt/2, dt/4, dt/8


def _damped_oscillator_errors(scheme, dts, t_end=1.0, omega=2 * np.pi, zeta=0.05):
    """x'' + 2ζωx' + ω²x = 0, x(0) = 1, v(0) = 0; exact
    x = e^(−ζωt)[cos ω_d t + (ζω/ω_d) sin ω_d t], v = −e^(−ζωt) (ω²/ω_d) sin ω_d t.
    Error at t_end: sqrt(Δx² + (Δv/ω)²)."""
    wd = omega * np.sqrt(1 - zeta**2)
    errors = []
    for dt in dts:
        integ = LinearIntegrator(np.eye(1), np.eye(1) * 2 * zeta * omega, np.eye(1) * omega**2,
                                 dt, scheme)
        integ.set_state([1.0], [0.0])
        for _ in range(int(round(t_end / dt))):
            integ.step()
        t = integ.time
        decay = np.exp(-zeta * omega * t)
        x = decay * (np.cos(wd * t) + zeta * omega / wd * np.sin(wd * t))
        v = -decay * omega**2 / wd * np.sin(wd * t)
        errors.append(np.hypot(integ.x[0] - x, (integ.v[0] - v) / omega))
    return np.array(errors)


def _manufactured_errors(scheme, dts, t_end=1.0):
    """3-DOF damped, forced system M a + C v + K x = f(t) (random SPD M, K; C = 0.02K + 0.1M)
    with the manufactured exact solution x_i(t) = sin(Ω_i t + φ_i), f = M x'' + C x' + K x.
    Exercises the αf-weighted load evaluation. Error at t_end: ‖(Δx, Δv)‖₂."""
    rng = np.random.default_rng(1)
    M, K = _random_spd(3, rng), _random_spd(3, rng, scale=40.0)
    C = 0.02 * K + 0.1 * M
    om, ph = np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.7, 1.3])
    xe = lambda t: np.sin(om * t + ph)
    ve = lambda t: om * np.cos(om * t + ph)
    ae = lambda t: -om**2 * np.sin(om * t + ph)
    load = lambda t: M @ ae(t) + C @ ve(t) + K @ xe(t)
    errors = []
    for dt in dts:
        integ = LinearIntegrator(M, C, K, dt, scheme, load=load)
        integ.set_state(xe(0.0), ve(0.0))
        for _ in range(int(round(t_end / dt))):
            integ.step()
        t = integ.time
        errors.append(np.sqrt(np.sum((integ.x - xe(t)) ** 2) + np.sum((integ.v - ve(t)) ** 2)))
    return np.array(errors)


@pytest.mark.parametrize("name", list(SCHEMES))
def test_second_order_damped_oscillator(name):
    """Damped free SDOF (ω = 2π, ζ = 0.05, t_end = 1 s, dt = 0.02 … 0.0025 s, ω·dt <= 0.13): the
    log–log slope of the final-time error vs dt is 2 within 0.1 for Newmark and generalized-α."""
    errors = _damped_oscillator_errors(SCHEMES[name], DTS)
    slope = _slope(DTS, errors)
    print(f"\n[order SDOF {name}] errors {errors}, slope {slope:.4f}")
    assert abs(slope - 2.0) <= 0.1


@pytest.mark.parametrize("name", list(SCHEMES))
def test_second_order_forced_mdof(name):
    """Damped, forced 3-DOF manufactured solution (see :func:`_manufactured_errors`), dt = 0.02 …
    0.0025 s: log–log error slope 2 within 0.1."""
    errors = _manufactured_errors(SCHEMES[name], DTS)
    slope = _slope(DTS, errors)
    print(f"\n[order forced MDOF {name}] errors {errors}, slope {slope:.4f}")
    assert abs(slope - 2.0) <= 0.1


def test_first_order_when_gamma_not_half():
    """Control for the order tests: Newmark with γ = 0.6, β = (γ + ½)²/4 is only first-order
    accurate (the truncation error contains (γ − ½)·dt), so the same measurement must give a
    slope of 1 within 0.1 on both problems."""
    scheme = GeneralizedAlpha.newmark(beta=0.3025, gamma=0.6)
    s1 = _slope(DTS, _damped_oscillator_errors(scheme, DTS))
    s2 = _slope(DTS, _manufactured_errors(scheme, DTS))
    print(f"\n[order control gamma=0.6] slopes {s1:.4f} (SDOF), {s2:.4f} (forced MDOF)")
    assert abs(s1 - 1.0) <= 0.1 and abs(s2 - 1.0) <= 0.1


# --------------------------------------------------------------------------------------------
# (c) parameters
# --------------------------------------------------------------------------------------------

def test_from_rho_inf_parameters():
    """Chung–Hulbert: αm = (2ρ∞−1)/(ρ∞+1), αf = ρ∞/(ρ∞+1), γ = ½ − αm + αf, β = ¼(1 − αm + αf)².
    ρ∞ = 1 → αm = αf = ½, β = ¼, γ = ½ (midpoint trapezoidal); ρ∞ = 0.5 → (0, 1/3, 4/9, 5/6);
    ρ∞ = 0 → (−1, 0, 1, 3/2). Newmark defaults: αm = αf = 0, β = ¼, γ = ½."""
    expected = {1.0: (0.5, 0.5, 0.25, 0.5), 0.5: (0.0, 1 / 3, 4 / 9, 5 / 6), 0.0: (-1.0, 0.0, 1.0, 1.5)}
    for rho, (am, af, beta, gamma) in expected.items():
        s = GeneralizedAlpha.from_rho_inf(rho)
        got = (s.alpha_m, s.alpha_f, s.beta, s.gamma)
        np.testing.assert_allclose(got, (am, af, beta, gamma), rtol=0, atol=1e-15)
    s = GeneralizedAlpha.from_rho_inf(0.9)
    assert s.gamma == pytest.approx(0.5 - s.alpha_m + s.alpha_f, abs=1e-15)
    assert s.beta == pytest.approx(0.25 * (0.5 + s.gamma) ** 2, abs=1e-15)
    nm = GeneralizedAlpha.newmark()
    assert (nm.alpha_m, nm.alpha_f, nm.beta, nm.gamma) == (0.0, 0.0, 0.25, 0.5)


@pytest.mark.parametrize("rho", [-0.1, -1e-12, 1.0 + 1e-12, 1.5, float("nan")])
def test_from_rho_inf_rejects_out_of_range(rho):
    """ρ∞ must lie in [0, 1] (outside, the scheme loses unconditional stability); NaN too."""
    with pytest.raises(ValueError):
        GeneralizedAlpha.from_rho_inf(rho)


# --------------------------------------------------------------------------------------------
# (d) numerical dissipation of a very stiff mode
# --------------------------------------------------------------------------------------------

OMEGA_DT = 1e4


def _stiff_sdof(scheme, dt=1e-3):
    omega = OMEGA_DT / dt
    return LinearIntegrator(np.eye(1), np.zeros((1, 1)), np.eye(1) * omega**2, dt, scheme)


def _amplification_matrix(scheme) -> np.ndarray:
    """One-step map (x, v, a)_n → (x, v, a)_{n+1}, built column by column from unit states."""
    A = np.zeros((3, 3))
    for j in range(3):
        integ = _stiff_sdof(scheme)
        state = np.eye(3)[j]
        integ.x, integ.v, integ.a = state[:1].copy(), state[1:2].copy(), state[2:].copy()
        integ.step()
        A[:, j] = [integ.x[0], integ.v[0], integ.a[0]]
    return A


@pytest.mark.parametrize("rho", [0.5, 0.9])
def test_generalized_alpha_high_frequency_amplification(rho):
    """ω·dt = 1e4: (i) the spectral radius of the one-step amplification matrix is ρ∞ within 2 %;
    (ii) free vibration from x0 = 1 at rest decays per step by ρ∞ within 3 %, measured as the
    geometric-mean ratio (A_400/A_200)^(1/200) of the amplitude A_n = sqrt(2E_n)/ω. (At ω·dt → ∞
    the three roots coalesce at −ρ∞, so the decay carries a slowly varying polynomial factor ~n²,
    which is why the ratio is taken over a long, late window; its bias there is 2^(2/200) − 1 ≈ 0.7 %;
    the window is short enough that ρ∞^400 does not underflow the energy.)"""
    scheme = GeneralizedAlpha.from_rho_inf(rho)
    radius = np.abs(np.linalg.eigvals(_amplification_matrix(scheme))).max()
    integ = _stiff_sdof(scheme)
    integ.set_state([1.0], [0.0])
    amp = {}
    while integ.step_index < 400:
        integ.step()
        if integ.step_index in (200, 400):
            amp[integ.step_index] = np.sqrt(2 * integ.energy())
    ratio = (amp[400] / amp[200]) ** (1 / 200)
    print(f"\n[dissipation rho_inf={rho}] spectral radius {radius:.5f}, per-step decay {ratio:.5f}")
    assert radius == pytest.approx(rho, rel=2e-2)
    assert ratio == pytest.approx(rho, rel=3e-2)


def test_generalized_alpha_rho_zero_annihilates_stiff_mode():
    """ρ∞ = 0 (asymptotic annihilation): spectral radius at ω·dt = 1e4 below 0.01."""
    radius = np.abs(np.linalg.eigvals(_amplification_matrix(GeneralizedAlpha.from_rho_inf(0.0)))).max()
    print(f"\n[dissipation rho_inf=0] spectral radius {radius:.2e}")
    assert radius < 1e-2


def test_newmark_no_high_frequency_dissipation():
    """Average-acceleration Newmark at ω·dt = 1e4: spectral radius 1 (within 1e-9) and the
    free-vibration amplitude sqrt(2E) is unchanged step by step (within 1e-9 over 800 steps)."""
    radius = np.abs(np.linalg.eigvals(_amplification_matrix(GeneralizedAlpha.newmark()))).max()
    integ = _stiff_sdof(GeneralizedAlpha.newmark())
    integ.set_state([1.0], [0.0])
    a0 = np.sqrt(2 * integ.energy())
    ratios = []
    for _ in range(800):
        integ.step()
        ratios.append(np.sqrt(2 * integ.energy()) / a0)
    dev = np.abs(np.array(ratios) - 1).max()
    print(f"\n[dissipation newmark] spectral radius {radius:.12f}, max amplitude deviation {dev:.2e}")
    assert radius == pytest.approx(1.0, abs=1e-9)
    assert dev <= 1e-9
