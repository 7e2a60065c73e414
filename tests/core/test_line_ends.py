"""The line's ends: pinned (they reflect) or absorbing (the wires run on as semi-infinite strings)."""
import math

import numpy as np
import pytest

from benchmarks.line_ends import heights
from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from tests.helpers import CASE, run_direct, short_line

ENDS = "catenary.line.ends"


def test_absorbing_ends_in_the_fast_and_the_reference_stepper_and_the_co_simulation():
    """The ends' dampers lie outside Rayleigh's C: the fast scheme adds their share of the
    right-hand side itself, and agrees with the refactorizing reference; the co-simulation with
    the monolithic solver."""
    preset = short_line(spans=6, **{**CASE, "simulation.start_position": 0.0, "simulation.duration": 1.0,
                                    ENDS: "absorbing"})
    fast = MonolithicSolver(preset).run()
    ref = MonolithicSolver(preset, reference=True).run()
    assert np.abs(fast.contact_force - ref.contact_force).max() < 1e-7
    assert np.abs(run_direct(preset) - fast.contact_force).max() < 1e-6
    pinned = MonolithicSolver(preset.replace(**{ENDS: "pinned"})).run()
    assert np.abs(pinned.contact_force - fast.contact_force).max() > 1.0      # the end moves now


def test_an_absorbing_end_reflects_much_less_than_a_pinned_one():
    """The pulse test of benchmarks/line_ends.py on a short line: the first echo of the end at the
    observation point, measured against the same line run on 12 spans further."""
    preset = short_line(spans=6)
    span, n = preset.catenary.line.span_length, 6
    pulse_x, observe_x = (n - 2.5) * span, (n - 1.25) * span
    wire = preset.catenary.contact_wire
    c = math.sqrt(wire.tension / wire.mass_per_length)
    duration = 2.5
    far = heights(preset, "pinned", n + 12, pulse_x, observe_x, duration)
    t = preset.simulation.time_step * np.arange(1, far.size + 1)
    arrive = 0.04 + (observe_x - pulse_x) / c
    echo = arrive + 2 * (n * span - observe_x) / c
    incident = np.abs(far[(t > arrive - 0.1) & (t < arrive + 0.5)]).max()
    first = (t > echo - 0.25) & (t < echo + 0.75)
    reflection = {ends: np.abs((heights(preset, ends, n, pulse_x, observe_x, duration) - far)[first]).max() / incident
                  for ends in ("pinned", "absorbing")}
    assert reflection["pinned"] > 0.25
    assert reflection["absorbing"] < 0.5 * reflection["pinned"]


def test_an_unknown_end_condition_is_named():
    with pytest.raises(ParameterError) as err:
        short_line(**{ENDS: "anchored"})
    assert err.value.field == "catenary.line.ends" and "pinned" in str(err.value)
