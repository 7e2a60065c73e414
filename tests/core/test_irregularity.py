"""Contact-wire irregularity: realized by the shape finding, nothing when zero, a spectral line at
v/λ for a sinusoid, and every part checked by name."""
import numpy as np
import pytest

from models.catenary.irregularity import IrregularityParams, RandomProfile
from models.catenary.model import CatenaryModel
from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from models.presets import load_preset
from tests.helpers import CASE, short_line

IRREGULAR = "catenary.line.irregularity"


def test_the_shape_finding_holds_every_deviated_design_height(tmp_path):
    """A measured-like profile (random, 3 mm rms) plus a CSV profile: the contact wire hangs at its
    deviated design height at every dropper and registration point within 1 mm (in fact exactly),
    and the deviation shows in the static shape between them too."""
    profile = tmp_path / "profile.csv"
    profile.write_text("position_m,deviation_m\n0,0\n200,0.004\n400,-0.002\n900,0\n")
    preset = load_preset("seed-350").replace(**{IRREGULAR: {"random": {"rms": 0.003, "seed": 7},
                                                            "profile": str(profile)}})
    model = CatenaryModel(preset.catenary)
    st, shape = model.stations, model.shape
    held = np.concatenate([st.dropper, st.support])
    assert np.abs(shape.contact_offset[held] - st.design_offset[held]).max() < 1e-3
    deviation = preset.catenary.line.irregularity.deviation(st.x, preset.catenary.line.length)
    assert 0.002 < deviation.std() < 0.006
    plain = CatenaryModel(load_preset("seed-350").catenary)
    assert np.abs((shape.contact_offset - plain.shape.contact_offset)[held] - deviation[held]).max() < 1e-12
    assert np.abs(shape.dropper_length - plain.shape.dropper_length).max() > 1e-3     # the droppers realize it


def test_zero_irregularity_changes_nothing():
    preset = short_line(**CASE)
    plain = MonolithicSolver(preset).run()
    zero = MonolithicSolver(preset.replace(**{IRREGULAR: {"sinusoids": [[25.0, 0.0, 0.3]],
                                                          "random": {"rms": 0.0}}})).run()
    assert np.array_equal(zero.contact_force, plain.contact_force)
    assert np.array_equal(zero.dropper_force, plain.dropper_force)
    assert not zero.layout.contact_irregularity.any()


def test_a_sinusoidal_irregularity_puts_a_line_at_v_over_its_wavelength():
    """λ = 40 m (4 mm) at 250 km/h: the change it makes to the contact force peaks at
    v/λ = 1.74 Hz (between the span-passing frequency 1.16 Hz and its harmonic 2.31 Hz); the
    pantograph keeps contact throughout (a shorter, 27 m wave at 300 km/h makes it lift off, and
    the impacts then spread the change over the band)."""
    base = short_line(spans=10, **{**CASE, "simulation.speed_kmh": 250.0, "simulation.start_position": 60.0,
                                   "simulation.duration": 7.0, "pantograph.static_uplift": 120.0})
    wavelength = 40.0
    plain = MonolithicSolver(base).run()
    wavy = MonolithicSolver(base.replace(**{IRREGULAR: {"sinusoids": [[wavelength, 0.004, 0.0]]}})).run()
    dt = base.simulation.time_step
    change = wavy.contact_force - plain.contact_force
    window = np.hanning(change.size)
    spectrum = 2.0 * np.abs(np.fft.rfft(window * change)) / window.sum()
    freqs = np.fft.rfftfreq(change.size, dt)
    band = (freqs > 0.5) & (freqs < 20.0)
    expected = base.simulation.speed / wavelength
    assert freqs[band][np.argmax(spectrum[band])] == pytest.approx(expected, abs=0.3)
    assert spectrum[band].max() > 1.0                                # newtons, not round-off
    assert (plain.contact_force > 0).all() and (wavy.contact_force > 0).all()


@pytest.mark.parametrize("table, field", [
    ({"sinusoids": [[25.0, 0.004]]}, "sinusoids[0]"),
    ({"sinusoids": [[-25.0, 0.004, 0.0]]}, "sinusoids[0].wavelength"),
    ({"sinusoids": [[25.0, 0.5, 0.0]]}, "sinusoids[0].amplitude"),
    ({"random": {"rms": -0.001}}, "random.rms"),
    ({"random": {"rms": 0.002, "wavelength_min": 50.0, "wavelength_max": 10.0}}, "random.wavelength_max"),
    ({"random": {"rms": 0.002, "seed": -1}}, "random.seed"),
    ({"profile": "no-such-profile.csv"}, "profile"),
    ({"roughness": 1.0}, "roughness"),
])
def test_bad_irregularity_parameters_are_refused_by_name(table, field):
    with pytest.raises(ParameterError) as err:
        load_preset("seed-350").replace(**{IRREGULAR: table})
    assert err.value.field == f"catenary.line.irregularity.{field}"


def test_a_bad_profile_file_is_named_with_its_row(tmp_path):
    bad = tmp_path / "profile.csv"
    bad.write_text("position_m,deviation_m\n0,0\n10,0.001,3\n")
    with pytest.raises(ParameterError, match="row 3 has 3 values"):
        IrregularityParams(profile=str(bad))
    bad.write_text("position_m,deviation_m\n0,0\n10,0.2\n")
    with pytest.raises(ParameterError, match="not plausible"):
        IrregularityParams(profile=str(bad))


def test_the_random_profile_has_its_rms_and_its_seed():
    line = 900.0
    x = np.linspace(0.0, line, 9001)
    a = RandomProfile(rms=0.004, seed=3).deviation(x, line)
    assert a.std() == pytest.approx(0.004, rel=0.3)
    assert np.array_equal(a, RandomProfile(rms=0.004, seed=3).deviation(x, line))
    assert not np.array_equal(a, RandomProfile(rms=0.004, seed=4).deviation(x, line))


def test_a_measured_profile_travels_inside_the_ssp(tmp_path):
    """export-ssp carries a profile file's CSV text, so the SSP works where the file is not."""
    import zipfile
    from xml.etree import ElementTree

    from master.ssp import export_case
    profile = tmp_path / "profile.csv"
    profile.write_text("position_m,deviation_m\n0,0\n120,0.003\n240,0\n")
    preset = short_line(**{**CASE, IRREGULAR: {"profile": str(profile)}})
    written, _ = export_case(preset, "en50318-2002", tmp_path / "case.ssp", build_dir=tmp_path / "fmus")
    ssd = ElementTree.fromstring(zipfile.ZipFile(written).read("SystemStructure.ssd"))
    values = {p.get("name"): next(iter(p)).get("value")
              for p in ssd.iter("{http://ssp-standard.org/SSP1/SystemStructureParameterValues}Parameter")}
    assert str(profile) not in zipfile.ZipFile(written).read("SystemStructure.ssd").decode()
    profile.unlink()
    carried = load_preset("en50318-2002").with_overrides(values["overrides"])
    assert carried.catenary.line.irregularity.deviation(np.array([60.0]), 240.0)[0] == pytest.approx(0.0015)
