"""The master's orderings and iterations with the in-process slaves (no FMI): Gauss–Seidel against
the monolithic solver, Jacobi with and without extrapolation, progress reports, explicit coupling,
iterations by state rollback."""

import numpy as np
import pytest

from master.cosim import CouplingOptions, Vehicle, cosimulate, direct_ports
from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from tests.helpers import CASE, run_direct, short_line


def test_gauss_seidel_reproduces_the_monolithic_step():
    preset = short_line(**CASE)
    mono = MonolithicSolver(preset).run().contact_force
    assert np.abs(run_direct(preset) - mono).max() < 1e-8 * mono.max()


def test_iterated_jacobi_equals_gauss_seidel():
    preset = short_line(**CASE)
    gs = run_direct(preset)
    jacobi = run_direct(preset, coupling="jacobi")
    iterated = run_direct(preset, coupling="jacobi", iterations=1)
    assert np.abs(jacobi - gs).max() > 1e-3          # plain Jacobi lags by one exchange
    assert np.abs(iterated - gs).max() < 1e-9 * gs.max()


def test_explicit_coupling_is_worse_than_implicit_and_iterations_help_it():
    preset = short_line(**CASE)
    mono = MonolithicSolver(preset).run().contact_force
    explicit = np.abs(run_direct(preset, explicit=True) - mono).max()
    assert explicit > 100 * np.abs(run_direct(preset) - mono).max()
    iterated = np.abs(run_direct(preset, explicit=True, iterations=3) - mono).max()
    assert iterated < 0.5 * explicit


def test_bad_coupling_is_refused():
    preset = short_line(**CASE)
    with pytest.raises(ParameterError, match="coupling"):
        run_direct(preset, coupling="newton")


def _jacobi_by_hand(preset, *, extrapolate):
    """Jacobi written out step by step: the catenary takes the force of t_n, or that force
    extrapolated linearly from t_(n-1) and t_n; the pantograph the wire of t_n."""
    from models.interface import BaseMotion, CatenaryInputs, PantographInputs
    cat, (pan,) = direct_ports(preset)
    sim = preset.simulation
    h, v = sim.time_step, sim.speed
    vehicle = Vehicle(sim.start_position, v)
    cat.initialize([vehicle.position(0.0)], v)
    (wire,) = cat.outputs()
    pan.initialize(PantographInputs.of(wire, BaseMotion(0.0, 0.0), v))
    forces = [pan.outputs().contact_force]
    for n in range(int(round(preset.duration / h))):
        f1 = forces[-1]
        f = 2 * f1 - forces[-2] if extrapolate and n > 0 else f1
        cat.step(n * h, h, [CatenaryInputs(vehicle.position(n * h), v, max(f, 0.0))])
        pan.step(n * h, h, PantographInputs.of(wire, BaseMotion(0.0, 0.0), v))
        (wire,) = cat.outputs()
        forces.append(pan.outputs().contact_force)
    return np.array(forces)


def test_jacobi_extrapolation_and_progress_do_what_they_say():
    """extrapolate=True and False each reproduce their hand-written Jacobi exactly and differ from
    each other; a progress callback is called with rising exchange counts up to the total and does
    not change the result (it once took the place of ``extrapolate``)."""
    preset = short_line(**CASE)
    on = run_direct(preset, coupling="jacobi")
    off = run_direct(preset, coupling="jacobi", extrapolate=False)
    assert np.array_equal(on, _jacobi_by_hand(preset, extrapolate=True))
    assert np.array_equal(off, _jacobi_by_hand(preset, extrapolate=False))
    assert np.abs(on - off).max() > 1e-3
    calls = []
    cat, pans = direct_ports(preset)
    sim = preset.simulation
    res = cosimulate(cat, pans, Vehicle(sim.start_position, sim.speed), duration=preset.duration,
                     options=CouplingOptions(exchange_period=sim.time_step, coupling="jacobi"),
                     progress=lambda i, n: calls.append((i, n)))
    n_steps = int(round(preset.duration / sim.time_step))
    assert calls and calls[-1] == (n_steps, n_steps)
    assert all(a[0] < b[0] for a, b in zip(calls, calls[1:])) and {n for _, n in calls} == {n_steps}
    assert np.array_equal(res.contact_force, on)


def test_cosimulate_takes_its_options_by_keyword_only():
    import inspect
    params = inspect.signature(cosimulate).parameters
    assert [p.name for p in params.values() if p.kind is p.POSITIONAL_OR_KEYWORD] == ["catenary", "pantographs",
                                                                                       "vehicle"]
    assert {"duration", "options", "progress"} <= {p.name for p in params.values() if p.kind is p.KEYWORD_ONLY}


@pytest.mark.parametrize("field, value", [("exchange_period", float("nan")), ("exchange_period", float("inf")),
                                          ("exchange_period", -1e-3), ("iterations", -1), ("iterations", 1.5),
                                          ("coupling", "newton")])
def test_coupling_options_are_validated(field, value):
    with pytest.raises(ParameterError, match=field):
        CouplingOptions(**{field: value})
    with pytest.raises(ParameterError, match="exchange_period"):
        CouplingOptions(exchange_period=0.0013).for_time_step(5e-4)

