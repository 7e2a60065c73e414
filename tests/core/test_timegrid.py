"""The time grids: every run ends on the line, whatever the speed; coarser grids are whole
multiples of the internal step."""
import numpy as np
import pytest

from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from models.presets import load_preset
from models.timegrid import step_count, whole_multiple
from tests.helpers import run_direct, short_line


@pytest.mark.parametrize("name", ["en50318-2002", "seed-350"])
def test_the_default_duration_ends_on_the_line_at_every_speed(name):
    preset = load_preset(name)
    for speed in np.arange(100.0, 501.0, 1.0):
        p = preset.replace(**{"simulation.duration": None, "simulation.speed_kmh": float(speed)})
        sim, length = p.simulation, p.catenary.line.length
        n = step_count(p.duration, sim.time_step)
        end = sim.start_position + sim.speed * n * sim.time_step
        assert end <= length * (1 + 1e-12), speed
        assert end > length - sim.speed * sim.time_step * (1 + 1e-9), speed       # and gets to its end


@pytest.mark.parametrize("speed", [250.0, 333.0, 350.0, 377.7])
def test_runs_to_the_end_of_the_line_finish(speed):
    """Started half a span before the end, with the default duration: both solvers finish there."""
    preset = short_line(**{"simulation.speed_kmh": speed, "simulation.start_position": 210.0,
                           "simulation.duration": None})
    mono = MonolithicSolver(preset).run()
    assert mono.position[-1] == pytest.approx(preset.catenary.line.length, abs=speed / 3.6 * 5e-4)
    cosim = run_direct(preset)
    assert np.abs(cosim - mono.contact_force).max() < 1e-8 * mono.contact_force.max()


def test_step_counts_never_pass_the_duration():
    assert step_count(1.0, 0.3) == 3
    assert step_count(7.2, 5e-4) == 14400
    assert step_count(0.6 - 1e-15, 1e-4) == 6000          # round-off below a whole step still counts it
    assert whole_multiple("h", 1e-3, 5e-4) == 2
    for bad in (0.0013, float("nan"), float("inf"), -1e-3, 0.0):
        with pytest.raises(ParameterError, match="h"):
            whole_multiple("h", bad, 5e-4)
