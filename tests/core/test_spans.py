"""A line described span by span: unequal spans, their own droppers, a changing encumbrance."""
import numpy as np
import pytest

from master.analysis import default_section
from models.catenary.model import CatenaryModel
from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from models.presets import load_preset
from tests.helpers import CASE, run_direct, short_line

LINE = "catenary.line"
#: six spans of 55-65 m, the third with its own seven droppers, the encumbrance rising by 0.3 m
SPANS = {f"{LINE}.n_spans": 6, f"{LINE}.span_lengths": [60.0, 55.0, 65.0, 58.0, 62.0, 60.0],
         f"{LINE}.span_dropper_positions": [[5.0, 15.0, 25.0, 35.0, 45.0, 55.0], [5.0, 18.0, 31.0, 44.0, 50.0],
                                            [4.0, 12.0, 22.0, 32.5, 43.0, 53.0, 61.0], [5.0, 20.0, 38.0, 53.0],
                                            [5.0, 17.0, 31.0, 45.0, 57.0], [5.0, 15.0, 25.0, 35.0, 45.0, 55.0]],
         f"{LINE}.encumbrances": [1.2, 1.2, 1.3, 1.4, 1.5, 1.5, 1.5]}


def _line(**changes):
    return short_line(spans=6, **{**SPANS, **changes})


@pytest.mark.parametrize("holds", [True, False])
def test_an_unequal_line_hangs_at_its_design_heights_and_balances_its_weight(holds):
    preset = _line(**{"catenary.supports.steady_arm_holds_height": holds, f"{LINE}.presag": 0.03})
    model = CatenaryModel(preset.catenary)
    st, shape = model.stations, model.shape
    assert np.allclose(st.x[st.support], np.concatenate([[0.0], np.cumsum(SPANS[f"{LINE}.span_lengths"])]))
    expected_x = np.concatenate([s + np.array(d)
                                 for s, d in zip(st.x[st.support], SPANS[f"{LINE}.span_dropper_positions"])])
    assert np.allclose(st.x[st.dropper], expected_x)
    assert list(np.bincount(st.dropper_span)) == [6, 5, 7, 4, 5, 6]
    held = st.dropper if not holds else np.concatenate([st.dropper, st.support[1:-1]])
    assert np.abs(shape.contact_offset[held] - st.design_offset[held]).max() < 1e-3
    total = (shape.support_force.sum() + shape.steady_arm_force.sum() + shape.end_reaction_contact.sum()
             + shape.end_reaction_messenger.sum())
    assert total == pytest.approx(shape.carried_weight, rel=1e-3)
    # the droppers reach up to the messenger's reference line: longer where the encumbrance is larger
    enc = np.interp(st.x[st.dropper], st.x[st.support], SPANS[f"{LINE}.encumbrances"])
    plain = CatenaryModel(preset.replace(**{f"{LINE}.encumbrances": ()}).catenary)
    assert np.abs(shape.dropper_length - plain.shape.dropper_length - (enc - 1.2)).max() < 0.02
    assert np.all(shape.dropper_force > 0)


def test_equal_spans_described_span_by_span_are_the_uniform_line():
    preset = short_line(**CASE)
    line, supports = preset.catenary.line, preset.catenary.supports
    n = line.n_spans + 1
    by_span = preset.replace(**{f"{LINE}.span_lengths": [line.span_length] * line.n_spans,
                                f"{LINE}.span_dropper_positions": [list(line.dropper_positions)] * line.n_spans,
                                f"{LINE}.encumbrances": [line.encumbrance] * n,
                                f"{LINE}.contact_wire_heights": [line.contact_wire_height] * n,
                                "catenary.supports.messenger_stiffnesses": [supports.messenger_stiffness] * n,
                                "catenary.supports.steady_arm_stiffnesses": [supports.steady_arm_stiffness] * n,
                                "catenary.supports.steady_arm_masses": [supports.steady_arm_mass] * n})
    a, b = MonolithicSolver(preset).run(), MonolithicSolver(by_span).run()
    assert np.abs(a.contact_force - b.contact_force).max() < 1e-9
    assert np.abs(a.dropper_force - b.dropper_force).max() < 1e-9


def test_each_support_takes_its_own_stiffness_and_mass():
    """A soft messenger support and a soft, heavy steady arm at the third support only: the static
    line is unchanged (the arm holds the design height), the wire under a point force there gives
    way more than at the other supports, and the static weight balance carries the heavier arm."""
    n = 7
    soft = {"catenary.supports.messenger_stiffnesses": [5e4, 5e4, 5e4, 5e3, 5e4, 5e4, 5e4],
            "catenary.supports.steady_arm_stiffnesses": [300.0] * 3 + [30.0] + [300.0] * 3,
            "catenary.supports.steady_arm_masses": [1.0] * 3 + [5.0] + [1.0] * 3}
    plain = CatenaryModel(short_line(spans=n - 1).catenary)
    varied = CatenaryModel(short_line(spans=n - 1, **soft).catenary)
    assert np.abs(varied.shape.dropper_length - plain.shape.dropper_length).max() < 1e-12
    assert varied.shape.steady_arm_force[2] == pytest.approx(plain.shape.steady_arm_force[2] + 4.0 * 9.81, abs=1e-6)
    total = (varied.shape.support_force.sum() + varied.shape.steady_arm_force.sum()
             + varied.shape.end_reaction_contact.sum() + varied.shape.end_reaction_messenger.sum())
    assert total == pytest.approx(varied.shape.carried_weight, rel=1e-3)

    def give(model, x):
        dofs, values = model.load_vector(x, 100.0)
        f = np.zeros(model.n_dof)
        f[dofs] = values
        return model.wire_displacement(np.linalg.solve(model.K.toarray(), f), x)[0]

    assert give(varied, 180.0) > 1.2 * give(plain, 180.0)
    assert give(varied, 60.0) == pytest.approx(give(plain, 60.0), rel=0.02)


#: the contact wire rising 0.1 m per span over spans 2 and 3 (a gradient of 1/600 between two kinks)
HEIGHTS = [5.3, 5.3, 5.3, 5.4, 5.5, 5.5, 5.5]


@pytest.mark.parametrize("holds", [True, False])
def test_a_graded_contact_wire_hangs_at_its_design_heights_and_its_kinks_load_the_supports(holds):
    """Where the design height changes gradient at a support, each wire's tension pulls there with
    T·(slope change): the steady arm holds it (or, unheld, the wire sags there), the messenger
    support carries the messenger's share; the line balances its weight."""
    changes = {"catenary.supports.steady_arm_holds_height": holds}
    level = CatenaryModel(short_line(spans=6, **changes).catenary)
    graded = CatenaryModel(short_line(spans=6, **{**changes, f"{LINE}.contact_wire_heights": HEIGHTS}).catenary)
    st, shape, p = graded.stations, graded.shape, graded.params
    heights = np.array(HEIGHTS) - HEIGHTS[0]
    slope = np.diff(HEIGHTS) / 60.0
    kink = slope[:-1] - slope[1:]                    # at the interior supports: 0, -1/600, 0, +1/600, 0
    assert np.abs(kink).max() == pytest.approx(1 / 600)
    static = graded.static_heights()
    design = np.interp(st.x, st.x[st.support], heights) + st.design_offset
    held = st.dropper if not holds else np.concatenate([st.dropper, st.support])
    assert np.abs(static[held] - design[held]).max() < 1e-3
    if holds:                                        # the kinks' loads on the supports
        support = shape.support_force - level.shape.support_force
        assert np.allclose(support, p.messenger_wire.tension * kink, atol=0.5)
        arm = shape.steady_arm_force - level.shape.steady_arm_force
        assert np.allclose(arm, p.contact_wire.tension * kink, atol=0.5)
    else:                                            # the unheld wire rises at the sag, dips at the crest
        drop = static[st.support[1:-1]] - heights[1:-1] - level.static_heights()[st.support[1:-1]]
        # the kink force T·Δs on a string held 5 m either side by the first droppers: Δs·a·b/(a + b)
        # (the droppers and the messenger give a little)
        expected = (1 / 600) * 5.0 * 5.0 / 10.0
        assert drop[1] == pytest.approx(expected, rel=0.1) and drop[3] == pytest.approx(-expected, rel=0.1)
        assert abs(drop[0]) < 1e-4
        assert np.abs(shape.steady_arm_force).max() == 0.0
    total = (shape.support_force.sum() + shape.steady_arm_force.sum() + shape.end_reaction_contact.sum()
             + shape.end_reaction_messenger.sum())
    assert total == pytest.approx(shape.carried_weight, rel=1e-3)
    # the droppers' lengths do not change: the whole system is raised
    assert np.abs(shape.dropper_length - level.shape.dropper_length).max() < (1e-9 if holds else 0.02)


def test_a_graded_line_runs_alike_in_the_co_simulation_and_the_monolithic_solver():
    """The pantograph follows the wire up the gradient: its head, against the level line's, rises
    with the design height (0.067 m over the run) to within 2 cm of dynamics."""
    level = short_line(spans=6, **{**CASE, "simulation.duration": 1.2})
    preset = level.replace(**{f"{LINE}.contact_wire_heights": HEIGHTS})
    mono = MonolithicSolver(preset).run()
    assert np.abs(run_direct(preset) - mono.contact_force).max() < 1e-6
    reference = np.interp(mono.position, np.arange(7) * 60.0, np.array(HEIGHTS) - HEIGHTS[0])
    assert reference[-1] > 0.06
    rise = mono.head_height - MonolithicSolver(level).run().head_height
    assert np.abs(rise - reference).max() < 0.02


def test_an_unequal_line_runs_alike_in_the_co_simulation_and_the_monolithic_solver():
    preset = _line(**{**CASE, "simulation.start_position": 60.0, "simulation.duration": 1.5})
    mono = MonolithicSolver(preset).run()
    assert np.abs(run_direct(preset) - mono.contact_force).max() < 1e-6
    assert (mono.slack_droppers > 0).any()


def test_the_analysis_takes_the_supports_where_they_are():
    supports = np.concatenate([[0.0], np.cumsum([60.0, 55.0, 65.0, 58.0, 62.0, 60.0, 50.0, 70.0])])
    # eight spans: two at each end left out, and three spans of run-in from the start
    assert default_section(60.0, 8, 0.0, supports[-1], supports) == (supports[3], supports[-3])
    assert default_section(60.0, 8, 30.0, supports[-1], supports) == (30.0 + supports[3], supports[-3])


@pytest.mark.parametrize("changes, field", [
    ({f"{LINE}.span_lengths": [60.0, 55.0]}, "span_lengths"),
    ({f"{LINE}.span_lengths": [60.0, 55.0, 2.0, 58.0, 62.0, 60.0]}, "span_lengths[2]"),
    ({f"{LINE}.span_dropper_positions": [[5.0]] * 5}, "span_dropper_positions"),
    ({f"{LINE}.span_dropper_positions": [[5.0]] * 5 + [[5.0, 70.0]]}, "span_dropper_positions[5][1]"),
    ({f"{LINE}.span_dropper_positions": [[5.0]] * 5 + [[30.0, 20.0]]}, "span_dropper_positions[5][1]"),
    ({f"{LINE}.encumbrances": [1.2] * 6}, "encumbrances"),
    ({f"{LINE}.contact_wire_heights": [5.3] * 6}, "contact_wire_heights"),
    ({"catenary.supports.messenger_stiffnesses": [5e4] * 6}, "catenary.supports.messenger_stiffnesses"),
    ({"catenary.supports.steady_arm_masses": [1.0] * 6 + [-1.0]}, "catenary.supports.steady_arm_masses[6]"),
    ({f"{LINE}.contact_wire_heights": [5.3] * 6 + [50.0]}, "contact_wire_heights[6]"),
    ({f"{LINE}.encumbrances": [1.2] * 6 + [-1.0]}, "encumbrances[6]"),
])
def test_bad_span_parameters_are_refused_by_name(changes, field):
    with pytest.raises(ParameterError) as err:
        short_line(spans=6, **changes)
    assert err.value.field == (field if field.startswith("catenary.") else f"catenary.line.{field}")


def test_a_span_list_of_k_id_needs_equal_dropper_counts():
    with pytest.raises(ParameterError, match="spring_stiffness"):
        _line(**{"catenary.droppers.spring_stiffness": [2e6] * 6})
    ok = _line(**{"catenary.droppers.spring_stiffness": [2e6] * 33})          # one per dropper of the line
    assert ok.catenary.droppers.spring_stiffness == (2e6,) * 33
    assert load_preset("seed-350").catenary.line.uniform


def test_each_span_may_have_its_own_presag():
    """Presag per span: the contact wire hangs at each span's parabola, held at the droppers."""
    presags = [0.0, 0.04, 0.0, 0.06, 0.02, 0.0]
    model = CatenaryModel(_line(**{f"{LINE}.presags": presags}).catenary)
    st, shape = model.stations, model.shape
    support_x = st.x[st.support]
    for i, sag in enumerate(presags):
        mine = st.dropper[st.dropper_span == i]
        xi = (st.x[mine] - support_x[i]) / (support_x[i + 1] - support_x[i])
        assert np.allclose(shape.contact_offset[mine], -4.0 * sag * xi * (1 - xi), atol=1e-9)
    with pytest.raises(ParameterError, match=r"presags\[1\]"):
        _line(**{f"{LINE}.presags": [0.0, 1.25, 0.0, 0.0, 0.0, 0.0]})
    with pytest.raises(ParameterError, match="presags"):
        _line(**{f"{LINE}.presags": [0.0, 0.01]})
