"""Stitched catenaries: a stitch wire at every interior support, clamped to the messenger, carrying
the droppers within its length."""
import numpy as np
import pytest

from models.catenary.assembly import MESSENGER, STITCH
from models.catenary.model import CatenaryModel
from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from models.presets import load_preset
from tests.helpers import CASE, run_direct, short_line

STITCH_WIRE = {"length": 18.0, "tension": 3500.0, "mass_per_length": 0.31, "EI": 5.0, "clamp_mass": 0.2}


def _stitched(**changes):
    return short_line(spans=5, **{"catenary.stitch_wire": STITCH_WIRE, **changes})


def _stitch_loads(model, k):
    """The stitch wire ``k``: its clamp stations, and the positions and downward loads (N) of the
    droppers that hang from it."""
    st, sh, c = model.stations, model.shape, model.params
    a, b = st.stitch_ends[k]
    on = (st.dropper > a) & (st.dropper < b)
    g = c.gravity
    load = (sh.dropper_force[on] + 0.5 * c.droppers.mass_per_length * sh.dropper_length[on] * g
            + c.droppers.clamp_mass_messenger * g)
    return a, b, st.x[st.dropper[on]], load


@pytest.mark.parametrize("holds", [True, False])
def test_a_stitched_line_hangs_at_its_design_heights_and_balances_its_weight(holds):
    preset = _stitched(**{"catenary.supports.steady_arm_holds_height": holds,
                          "catenary.line.irregularity": {"random": {"rms": 0.003, "seed": 2}}})
    model = CatenaryModel(preset.catenary)
    st, shape = model.stations, model.shape
    # a stitch wire at each of the four interior supports, 9 m either side, two droppers on each
    assert st.stitch_ends.shape == (4, 2)
    assert np.allclose(st.x[st.stitch_ends] - st.x[st.support[1:-1], None], [-9.0, 9.0])
    on = st.dropper_wire == STITCH
    assert on.sum() == 8
    assert np.all(np.abs(st.x[st.dropper[on]] - st.x[st.support[np.rint(st.x[st.dropper[on]] / 60.0).astype(int)]])
                  < 9.0)
    assert np.all(st.dropper_wire[~on] == MESSENGER)
    held = st.dropper if not holds else np.concatenate([st.dropper, st.support[1:-1]])
    assert np.abs(shape.contact_offset[held] - st.design_offset[held]).max() < 1e-3
    total = (shape.support_force.sum() + shape.steady_arm_force.sum() + shape.end_reaction_contact.sum()
             + shape.end_reaction_messenger.sum())
    assert total == pytest.approx(shape.carried_weight, rel=1e-3)
    # the stitch wire hangs below the messenger: at its clamps it is at the messenger's height
    ends = st.stitch_ends.ravel()
    assert np.abs(shape.stitch_offset[ends] - shape.messenger_offset[ends]).max() < 1e-12
    assert np.all(shape.stitch_offset[st.support[1:-1]] < shape.messenger_offset[st.support[1:-1]] - 0.05)
    assert np.isnan(shape.stitch_offset[: st.stitch_ends[0, 0]]).all()


def test_the_stitch_wire_sags_as_a_tensioned_string_under_its_droppers():
    """Hand calculation: a string of tension T between its clamps carries its weight and the
    droppers' loads; its sag below the chord is M(x)/T with M the simply supported span's bending
    moment, and the vertical components of its tension at the clamps carry the loads. The wire's
    bending stiffness rounds the kinks under the droppers over √(EI/T) (4 cm with EI = 5 N·m²,
    about 0.5 mm of sag), so a nearly limp stitch wire is the string of the hand calculation; and
    the beam elements' continuous slope rounds a kink over an element (1.2 mm of sag with 1 m
    elements), so the elements are graded to 5 cm at the droppers."""
    model = CatenaryModel(_stitched(**{"catenary.stitch_wire.EI": 0.01,
                                       "catenary.line.clamp_element_length": 0.05}).catenary)
    st, sh = model.stations, model.shape
    stitch = model.params.stitch_wire
    w = stitch.mass_per_length * model.params.gravity
    for k in range(st.stitch_ends.shape[0]):
        a, b, xd, load = _stitch_loads(model, k)
        xa, xb = st.x[a], st.x[b]
        span = xb - xa
        reaction = (load * (xb - xd)).sum() / span + 0.5 * w * span
        inside = np.arange(a + 1, b)
        x = st.x[inside]
        moment = reaction * (x - xa) - (load[None, :] * np.clip(x[:, None] - xd[None, :], 0.0, None)).sum(axis=1) \
            - 0.5 * w * (x - xa) ** 2
        chord = sh.stitch_offset[a] + (sh.stitch_offset[b] - sh.stitch_offset[a]) * (x - xa) / span
        sag = chord - sh.stitch_offset[inside]
        assert np.abs(sag - moment / stitch.tension).max() < 2e-4
        assert sag.max() > 0.05
        # T·(θ_b − θ_a) carries every load on the stitch wire
        carried = stitch.tension * (sh.stitch_slope[b] - sh.stitch_slope[a])
        assert carried == pytest.approx(load.sum() + w * span, rel=1e-2)


def test_the_stitched_preset_hangs_and_its_droppers_hang_from_their_wires():
    model = CatenaryModel(load_preset("stitched").catenary)
    st, sh = model.stations, model.shape
    assert st.stitch_ends.shape == (model.params.line.n_spans - 1, 2)
    assert (st.dropper_wire == STITCH).sum() == 4 * (model.params.line.n_spans - 1)
    assert np.abs(sh.contact_offset[st.dropper] - st.design_offset[st.dropper]).max() < 1e-3
    assert np.all(sh.dropper_force > 0) and np.all(sh.dropper_length > 0.5)


@pytest.mark.parametrize("dropper", ["rod", "beam", "spring"])
def test_a_stitched_line_runs_alike_in_every_solver(dropper):
    """The fast stepper, the refactorizing reference and the co-simulation of the slaves solve the
    same stitched line, with droppers going slack."""
    preset = _stitched(**{**CASE, "simulation.dropper_model": dropper, "simulation.duration": 0.8})
    fast = MonolithicSolver(preset).run()
    ref = MonolithicSolver(preset, reference=True).run()
    assert np.abs(fast.contact_force - ref.contact_force).max() < 1e-7
    assert np.abs(fast.dropper_force - ref.dropper_force).max() < 1e-7
    assert np.abs(run_direct(preset) - fast.contact_force).max() < 1e-6
    assert (fast.slack_droppers > 0).any()


def test_the_stitch_wire_softens_the_line_at_the_support():
    """A stitch wire evens out the elasticity along the span: the static uplift under a point force
    at the support grows, at mid-span it hardly changes."""
    simple, stitched = short_line(spans=5), _stitched()

    def uplift(preset, x):
        model = CatenaryModel(preset.catenary)
        dofs, values = model.load_vector(x, 100.0)
        f = np.zeros(model.n_dof)
        f[dofs] = values
        q = np.linalg.solve(model.K.toarray(), f)
        return model.wire_displacement(q, x)[0]

    at_support = uplift(stitched, 120.0) / uplift(simple, 120.0)
    mid_span = uplift(stitched, 150.0) / uplift(simple, 150.0)
    assert at_support > 1.2
    assert abs(mid_span - 1.0) < 0.1


@pytest.mark.parametrize("changes, field", [
    ({"catenary.stitch_wire": {**STITCH_WIRE, "length": 70.0}}, "catenary.stitch_wire.length"),
    ({"catenary.stitch_wire": {**STITCH_WIRE, "tension": -1.0}}, "catenary.stitch_wire.tension"),
    ({"catenary.stitch_wire": {**STITCH_WIRE, "mass_per_length": 0.0}}, "catenary.stitch_wire.mass_per_length"),
    ({"catenary.stitch_wire": {**STITCH_WIRE, "clamp_mass": -0.1}}, "catenary.stitch_wire.clamp_mass"),
    ({"catenary.stitch_wire": {"length": 18.0}}, "catenary.stitch_wire.tension"),
    ({"catenary.stitch_wire": {**STITCH_WIRE, "colour": 1}}, "catenary.stitch_wire.colour"),
])
def test_bad_stitch_wire_parameters_are_refused_by_name(changes, field):
    with pytest.raises(ParameterError) as err:
        short_line(spans=5, **changes)
    assert err.value.field == field
