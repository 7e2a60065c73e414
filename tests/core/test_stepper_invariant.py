"""The fast catenary stepper with linear droppers and supports and no contact force is the plain
generalized-α integrator of M, C, K: the same trajectory as LinearIntegrator to round-off."""
import numpy as np

from models.catenary.model import CatenaryModel
from models.catenary.stepper import CatenaryStepper, StepPrediction
from models.integrators import GeneralizedAlpha, LinearIntegrator
from tests.helpers import short_line


def test_fast_stepper_without_switching_elements_equals_the_linear_integrator():
    preset = short_line(spans=3, **{"catenary.droppers.tension_only": False})
    params = preset.catenary
    assert params.supports.messenger_stiffness_uplift is None          # the supports are linear too
    model = CatenaryModel(params, "rod")
    dt = preset.simulation.time_step
    scheme = GeneralizedAlpha.from_rho_inf(0.8)
    fast = CatenaryStepper(model, dt, scheme)
    assert fast.nonlinear.size == 0
    linear = LinearIntegrator(model.M, model.C, model.K, dt, scheme)
    rng = np.random.default_rng(11)
    x0 = 1e-3 * rng.normal(size=model.n_dof)                           # a rough, non-equilibrium start
    linear.set_state(x0, np.zeros(model.n_dof))
    n_el = model.bilinear.n
    fast.restore({"x": linear.x, "v": linear.v, "a": linear.a, "lam": np.zeros(n_el),
                  "load_dofs": np.zeros(0, dtype=np.int64), "load_values": np.zeros(0),
                  "contact_forces": np.zeros(1), "wire_heights": np.zeros(1), "wire_velocities": np.zeros(1),
                  "active": np.zeros(1, dtype=bool)})
    position = 0.5 * model.length
    worst = 0.0
    for _ in range(300):
        linear.step()
        fast.solve_force(fast.predict([position]), [0.0])
        worst = max(worst, float(np.abs(fast.x - linear.x).max() / np.abs(linear.x).max()))
    assert worst < 1e-12
    assert np.abs(linear.x - x0).max() > 1e-4                          # the wires did move
    assert isinstance(fast.predict([position]), StepPrediction)          # the two-phase protocol's record
