"""The graded mesh near the dropper clamps: sizes, the static shape on it, and unchanged 0–20 Hz results."""
import numpy as np
import pytest

from master.analysis import lowpass
from models.catenary.assembly import CONTACT
from models.catenary.geometry import build_stations
from models.catenary.mesh import gap_sizes
from models.catenary.model import CatenaryModel
from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from tests.core.test_statics import absolute_static_solve
from tests.helpers import short_line


@pytest.mark.parametrize("left, right", [(True, True), (True, False), (False, True)])
@pytest.mark.parametrize("gap", [9.0, 4.5, 0.7])
def test_graded_sizes_fill_the_gap_and_grow_from_the_clamp(gap, left, right):
    sizes = np.array(gap_sizes(gap, 1.0, 0.05, 1.5, left=left, right=right))
    assert sizes.sum() == pytest.approx(gap, rel=1e-12)
    assert sizes.max() <= 1.6
    ratios = sizes[1:] / sizes[:-1]
    assert np.all(ratios <= 1.5 * 1.01) or not (left and not right)   # growing away from a left clamp
    if gap > 1.0:
        if left:
            assert sizes[0] == pytest.approx(0.05, rel=0.05)
        if right:
            assert sizes[-1] == pytest.approx(0.05, rel=0.05)
    assert gap_sizes(gap, 1.0, None, left=left, right=right) == [gap / max(1, round(gap))] * max(1, round(gap))


def test_stations_keep_every_dropper_and_support_on_a_node():
    line = short_line(**{"catenary.line.clamp_element_length": 0.05}).catenary.line
    st = build_stations(line)
    assert np.all(np.diff(st.x) > 0)
    xs = (np.arange(line.n_spans)[:, None] * line.span_length + np.asarray(line.dropper_positions)[None, :]).ravel()
    assert np.allclose(st.x[st.dropper], xs, atol=1e-12)
    assert np.allclose(st.x[st.support], np.arange(line.n_spans + 1) * line.span_length, atol=1e-12)
    le = st.element_lengths
    assert le.min() == pytest.approx(0.05, rel=0.05) and le.max() <= 1.1 * line.element_length
    assert st.n - 1 == line.elements_per_span() * line.n_spans


def test_static_shape_on_a_graded_mesh_holds_the_design_heights():
    preset = short_line(spans=5, **{"catenary.line.clamp_element_length": 0.05, "catenary.line.presag": 0.055})
    model = CatenaryModel(preset.catenary)
    q = absolute_static_solve(model)
    st = model.stations
    err = np.abs(q[model.dofs.index(CONTACT, "w", st.dropper)] - st.design_offset[st.dropper])
    assert err.max() < 1e-3
    uniform = CatenaryModel(short_line(spans=5, **{"catenary.line.presag": 0.055}).catenary)
    assert np.allclose(model.shape.dropper_length, uniform.shape.dropper_length, atol=1e-3)   # mesh error
    assert model.shape.carried_weight == pytest.approx(uniform.shape.carried_weight, rel=1e-9)


def test_a_graded_mesh_keeps_the_low_frequency_contact_force():
    """Grading at the clamps moves the 0–20 Hz contact force towards a uniformly fine mesh's, not
    away from it (the contact force's own mesh error lies between the clamps)."""
    preset = short_line(**{"simulation.speed_kmh": 300.0, "simulation.start_position": 60.0,
                           "simulation.duration": 0.6})
    dt = preset.simulation.time_step

    def force(**changes):
        return lowpass(MonolithicSolver(preset.replace(**changes)).run().contact_force, dt)
    fine = force(**{"catenary.line.element_length": 0.125})
    uniform, graded = force(), force(**{"catenary.line.clamp_element_length": 0.1})
    assert np.abs(graded - fine).max() < np.abs(uniform - fine).max()
    assert abs(graded.std() - fine.std()) < 0.01 * fine.std()
    assert abs(graded.mean() - fine.mean()) < 0.005 * fine.mean()


def test_grading_parameters_are_checked():
    with pytest.raises(ParameterError, match="clamp_element_length"):
        short_line(**{"catenary.line.clamp_element_length": -0.1})
    with pytest.raises(ParameterError, match="grading_ratio"):
        short_line(**{"catenary.line.grading_ratio": 5.0})
