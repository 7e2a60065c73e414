"""Tension-only droppers and bilinear supports: slackening, and the fast scheme against the
refactorizing reference over whole runs."""
import numpy as np
import pytest

from models.coupling.monolithic import MonolithicSolver
from tests.helpers import short_line

HARD_UPLIFT = {"pantograph.static_uplift": 260.0, "simulation.speed_kmh": 300.0,
               "simulation.start_position": 70.0, "simulation.duration": 0.5}


def _relative(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("dropper", ["rod", "beam", "spring"])
def test_droppers_go_slack_and_fast_scheme_matches_reference(dropper):
    preset = short_line(**HARD_UPLIFT)
    fast = MonolithicSolver(preset.with_dropper_model(dropper)).run()
    ref = MonolithicSolver(preset.with_dropper_model(dropper), reference=True).run()
    forces = fast.dropper_force
    scale = np.abs(forces).max()
    assert forces.min() >= -1e-9 * scale, "a dropper pushed"
    slack = np.abs(forces) <= 1e-9 * scale
    assert slack.any(axis=0).sum() >= 2, "the run never slackened a dropper"
    assert fast.slack_droppers.max() >= 2
    assert _relative(fast.contact_force, ref.contact_force) < 1e-8
    assert _relative(fast.dropper_force, ref.dropper_force) < 1e-8
    assert _relative(fast.support_uplift, ref.support_uplift) < 1e-8


def test_linear_droppers_carry_compression():
    preset = short_line(**{**HARD_UPLIFT, "catenary.droppers.tension_only": False})
    result = MonolithicSolver(preset.with_dropper_model("rod")).run()
    assert result.dropper_force.min() < -1.0
    assert result.slack_droppers.max() == 0


def test_bilinear_supports_match_reference():
    """Messenger supports four times softer once unloaded: a second piecewise-linear law. Linear
    droppers pass the (exaggerated) uplift on to the messenger, so that the supports unload."""
    preset = short_line(**{**HARD_UPLIFT, "catenary.supports.messenger_stiffness_uplift": 12500.0,
                           "catenary.droppers.tension_only": False,
                           "pantograph.static_uplift": 3000.0, "simulation.start_position": 100.0})
    fast = MonolithicSolver(preset.with_dropper_model("rod")).run()
    ref = MonolithicSolver(preset.with_dropper_model("rod"), reference=True).run()
    assert (fast.support_force < 0).any(), "no support was unloaded"
    assert _relative(fast.support_force, ref.support_force) < 1e-8
    assert _relative(fast.contact_force, ref.contact_force) < 1e-8


def test_unit_diagonal_solve_matches_lapack():
    """The stepper's one-vector solve (unit-diagonal form of the banded factor) against LAPACK's
    dpbtrs and the assembled matrix, for a rod and a beam model."""
    from scipy.linalg import lapack

    from models.coupling.monolithic import MonolithicSolver
    from models.presets import load_preset
    rng = np.random.default_rng(3)
    for model in ("rod", "beam"):
        step = MonolithicSolver(load_preset("en50318-2002").replace(**{"simulation.dropper_model": model})).cat_step
        b = rng.standard_normal(step.model.n_dof)
        keep = b.copy()
        x = step._solve(b)
        ref = lapack.dpbtrs(step._chol, b[:, None])[0][:, 0]
        assert np.array_equal(b, keep)                                 # the right-hand side is left alone
        assert np.abs(x - ref).max() <= 1e-12 * np.abs(ref).max()
        c = step.coef
        k_eff = c.m_eff * step.model.M + c.c_eff * step.model.C + c.k_eff * step.model.K
        assert np.abs(k_eff @ x - b).max() <= 1e-9 * np.abs(b).max()
