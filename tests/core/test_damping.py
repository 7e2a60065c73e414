"""The droppers' own damping (catenary.damping.dropper_beta / dropper_ratio): where it enters the
assembled C, the modes it changes and those it leaves alone, and the fast stepper's share of it."""
import numpy as np
import pytest
import scipy.linalg

from models.catenary.model import DROPPER, CatenaryModel
from models.catenary.stepper import CatenaryStepper, StepperBase
from models.integrators import GeneralizedAlpha
from tests.helpers import short_line


def _models(**damping):
    preset = short_line(spans=2, element_length=2.0)
    changed = preset.replace(**{f"catenary.damping.{k}": v for k, v in damping.items()})
    return CatenaryModel(preset.catenary), CatenaryModel(changed.catenary)


def _dropper_energy_share(model):
    """Undamped ω (rad/s), mass-normalized modes and the share of each mode's strain energy in the
    droppers' axial elements."""
    lam, phi = scipy.linalg.eigh(model.K.toarray(), model.M.toarray())
    droppers = model.bilinear.kind == DROPPER
    b = model.bilinear.matrix(model.n_dof).toarray()[:, droppers]
    share = ((b.T @ phi) ** 2 * model.bilinear.stiffness[droppers][:, None]).sum(0) / lam
    return np.sqrt(lam), phi, share, b


def _damped_ratio(model, omega):
    """ζ = −Re λ/|λ| of the damped eigenvalue nearest i·omega."""
    n = model.n_dof
    M, K, C = model.M.toarray(), model.K.toarray(), model.C.toarray()
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = scipy.linalg.eigvals(a)
    near = lam[np.argmin(np.abs(lam - 1j * omega))]
    return float(-near.real / abs(near))


def test_dropper_damping_is_its_own_term_of_c():
    """C changes by exactly (β_d − β)·Σ k_d b bᵀ over the droppers, and the droppers' element
    damping (their share of C in the piecewise-linear force) is β_d·k_d; the supports keep β."""
    base, changed = _models(dropper_beta=5e-6)
    _, _, _, b = _dropper_energy_share(base)
    droppers = base.bilinear.kind == DROPPER
    k_d = base.bilinear.stiffness[droppers]
    beta = base.params.damping.beta
    assert np.abs((changed.C - base.C).toarray() - (5e-6 - beta) * (b * k_d) @ b.T).max() == 0.0
    assert np.array_equal(changed.bilinear.damping[droppers], 5e-6 * k_d)
    assert np.array_equal(changed.bilinear.damping[~droppers], base.bilinear.damping[~droppers])
    assert np.array_equal((changed.M - base.M).toarray(), 0 * base.M.toarray())
    assert base.extra_dampers[2].size == 0                # the default adds nothing


def test_dropper_damping_changes_the_dropper_clamp_mode_only():
    """Droppers at ζ_d = 1 % at 450 Hz (β_d = 7.1e-6 s, against the wires' 1e-4 s): the mode with
    most of its strain energy in the droppers (the clamp mode of this coarse line) loses damping as
    α/(2ω) + [β(1 − s) + β_d s]ω/2 (s its dropper share; first order in the non-proportional part)
    and a mode whose droppers hardly stretch (s ~ 1e-8) keeps its damping."""
    base, changed = _models(dropper_ratio=0.01, dropper_frequency=450.0)
    omega, _, share, _ = _dropper_energy_share(base)
    d = changed.params.damping
    clamp = int(np.argmax(share))
    free = int(np.argmin(share[:40]))
    assert share[clamp] > 0.5 and share[free] < 1e-6
    before, after = _damped_ratio(base, omega[clamp]), _damped_ratio(changed, omega[clamp])
    s, w = share[clamp], omega[clamp]
    expected = d.alpha / (2 * w) + (d.beta * (1 - s) + d.dropper * s) * w / 2
    print(f"\n[dropper damping] clamp mode {omega[clamp] / (2 * np.pi):.1f} Hz (share {share[clamp]:.2f}): "
          f"zeta {before:.5f} -> {after:.5f} (first order {expected:.5f}); mode at "
          f"{omega[free] / (2 * np.pi):.3f} Hz: {_damped_ratio(base, omega[free]):.7f} -> "
          f"{_damped_ratio(changed, omega[free]):.7f}")
    assert after < 0.7 * before
    assert after == pytest.approx(expected, rel=0.05)
    assert _damped_ratio(changed, omega[free]) == pytest.approx(_damped_ratio(base, omega[free]), rel=1e-5)


@pytest.mark.parametrize("ends", ["pinned", "absorbing"])
def test_the_fast_steppers_right_hand_side_has_the_droppers_own_damping(ends):
    """The fast stepper's r_n = M·pm + K·pk + (αM + βK + C_x)·pc, assembled without C, equals the
    one with the model's C, for a random state."""
    preset = short_line(spans=2, element_length=2.0, **{
        "catenary.damping.dropper_beta": 3e-5, "catenary.line.ends": ends})
    model = CatenaryModel(preset.catenary)
    step = CatenaryStepper(model, 1e-3, GeneralizedAlpha.from_rho_inf(0.9))
    rng = np.random.default_rng(1)
    step._state = rng.standard_normal((3, model.n_dof))
    step._bind()
    assert np.allclose(step._known_rhs(), StepperBase._known_rhs(step), rtol=1e-12, atol=1e-9)
