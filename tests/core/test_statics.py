"""Shape finding against a full static solve of the assembled model, and static force balance."""
import numpy as np
import pytest
from scipy.sparse.linalg import spsolve

from models.catenary.assembly import CONTACT, MESSENGER
from models.catenary.model import CatenaryModel
from models.presets import load_preset
from tests.helpers import short_line


def absolute_static_solve(model: CatenaryModel) -> np.ndarray:
    """Solve K q = gravity + pre-forces for the absolute offsets from the reference lines.

    Droppers have unstretched lengths L0 = L − F0/k and supports and steady arms carry their
    static forces through pre-compressed springs; nothing here reuses the shape-finding solves.
    """
    bl = model.bilinear
    st = model.stations
    shape = model.shape
    f = model.gravity_load()
    enc = model.params.line.encumbrance
    b = bl.matrix(model.n_dof).tocsc()
    nd = st.dropper.size
    unstretched = shape.dropper_length - shape.dropper_force / bl.stiffness[:nd]
    pre = np.zeros(bl.n)
    pre[:nd] = bl.stiffness[:nd] * (enc - unstretched)           # spring force at zero offset
    pre[nd:] = shape.support_force                               # support spring: F = F0 + k·(−w)
    f -= b @ pre
    arm = model.registration_dofs()
    f[arm] += shape.steady_arm_force
    return spsolve(model.K.tocsc(), f)


@pytest.mark.parametrize("dropper", ["rod", "beam", "spring"])
@pytest.mark.parametrize("presag", [0.0, 0.055])
def test_contact_wire_hangs_at_design_heights(dropper, presag):
    preset = short_line(spans=5, **{"catenary.line.presag": presag})
    model = CatenaryModel(preset.catenary, dropper)
    q = absolute_static_solve(model)
    st = model.stations
    wc = model.dofs.index(CONTACT, "w", st.dropper)
    err = np.abs(q[wc] - st.design_offset[st.dropper])
    assert err.max() < 1e-3, f"contact wire off its design height by {err.max() * 1000:.3f} mm"
    arm = model.registration_dofs()
    assert np.abs(q[arm] - st.design_offset[st.support[1:-1]]).max() < 1e-3
    wm = model.dofs.index(MESSENGER, "w", st.support[1:-1])
    assert np.abs(q[wm]).max() < 1e-3          # the messenger sits on its supports
    # the dropper lengths are consistent with the solved shape
    wmd = model.dofs.index(MESSENGER, "w", st.dropper)
    length = preset.catenary.line.encumbrance + q[wmd] - q[wc]
    assert np.abs(length - model.shape.dropper_length).max() < 1e-3


@pytest.mark.parametrize("name", ["en50318-2002", "seed-350"])
@pytest.mark.parametrize("holds", [True, False])
def test_static_force_balance(name, holds):
    preset = load_preset(name).replace(**{"catenary.supports.steady_arm_holds_height": holds})
    model = CatenaryModel(preset.catenary)
    shape, p = model.shape, preset.catenary
    g = p.gravity
    # contact wire: droppers + steady arms + its two end reactions carry the wire, clamps, arm
    # masses and the lower half of every dropper
    carried_by_contact_wire = (p.contact_wire.mass_per_length * p.line.length
                               + shape.dropper_length.size * p.droppers.clamp_mass_contact
                               + (model.stations.support.size - 2) * p.supports.steady_arm_mass
                               + 0.5 * p.droppers.mass_per_length * shape.dropper_length.sum()) * g
    reactions = shape.dropper_force.sum() + shape.steady_arm_force.sum() + shape.end_reaction_contact.sum()
    assert reactions == pytest.approx(carried_by_contact_wire, rel=1e-3)
    # whole catenary: messenger supports, steady arms and all end reactions carry everything
    total = (shape.support_force.sum() + shape.steady_arm_force.sum() + shape.end_reaction_contact.sum()
             + shape.end_reaction_messenger.sum())
    assert total == pytest.approx(shape.carried_weight, rel=1e-3)
    assert np.all(shape.dropper_force > 0)
    if not holds:
        assert np.all(shape.steady_arm_force == 0)


def test_presag_kink_forces():
    """A parabolic presag p over span L: tension T bends the wire upward by T·8p/L² per metre, which
    unloads the inner droppers by that times their spacing; with the arm not holding the height, the
    wire is level between the end droppers of two spans, and the kink T·Δslope of the design polygon
    at an end dropper adds to its load."""
    base = load_preset("en50318-2002").replace(**{"catenary.supports.steady_arm_holds_height": False})
    presag, span, tension = 0.055, 60.0, 20000.0
    level = CatenaryModel(base.catenary).shape.dropper_force
    sag = CatenaryModel(base.replace(**{"catenary.line.presag": presag}).catenary).shape.dropper_force
    pos = np.array(base.catenary.line.dropper_positions)
    span3 = slice(18, 27)        # an inner span, away from the pinned line ends
    d_level, d_sag = level[span3], sag[span3]
    inner = 4                    # mid-span dropper, spacing 6.5 m on both sides
    expected = tension * 8 * presag / span**2 * 6.5
    assert d_level[inner] - d_sag[inner] == pytest.approx(expected, rel=0.02)
    design = -4 * presag * pos / span * (1 - pos / span)
    # the wire is level between the end droppers of two spans, then slopes down to dropper 2
    kink = -(design[1] - design[0]) / (pos[1] - pos[0])
    assert d_sag[0] - d_level[0] == pytest.approx(tension * kink, rel=0.03)
    ratio = d_sag[0] / d_level[0]
    assert 1.3 < ratio < 1.7, ratio            # this geometry: about ×1.5 on the end droppers


def test_encumbrance_too_small_is_refused():
    preset = load_preset("en50318-2002")
    with pytest.raises(ValueError, match="encumbrance"):
        CatenaryModel(preset.replace(**{"catenary.line.encumbrance": 0.3}).catenary)
