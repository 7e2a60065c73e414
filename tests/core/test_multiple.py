"""Several pantographs on one line: the coupled solvers agree with each other, and the physics
checks of multiple traction hold (a pantograph that never meets the line changes nothing, identical
pantographs on a quiet line see the same line, each mean force balances its uplift, roof motion
shows at its frequency)."""
import numpy as np
import pytest

from master.analysis import contact_statistics
from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from models.presets import load_preset
from tests.helpers import CASE, run_direct_all, short_line


def _train(count, spacing, **changes):
    return short_line(spans=6, **{**CASE, "simulation.duration": 1.0, "train.pantographs": count,
                                  "train.spacing": spacing, **changes})


def test_fast_stepper_equals_the_refactorizing_reference_with_three_pantographs():
    """Three pantographs, the last one entering the line during the run (it starts before it): the
    fast scheme and the semi-smooth Newton reference solve the same coupled step."""
    preset = _train(3, 40.0, **{"simulation.duration": 0.5, "simulation.start_position": 70.0})
    assert preset.start_positions()[-1] < 0.0 < preset.start_positions()[-1] + preset.simulation.speed * 0.5
    fast = MonolithicSolver(preset).run()
    ref = MonolithicSolver(preset, reference=True).run()
    assert fast.contact_forces.shape == (fast.time.size, 3)
    assert np.abs(fast.contact_forces - ref.contact_forces).max() < 1e-7
    assert np.abs(fast.dropper_force - ref.dropper_force).max() < 1e-7
    assert (fast.slack_droppers > 0).any()                 # the switching elements took part


@pytest.mark.parametrize("count, spacing", [(2, 20.0), (3, 25.0)])
def test_gauss_seidel_slaves_reproduce_the_monolithic_solver(count, spacing):
    """Each pantograph solving its own contact against its port's affine wire model, at the default
    exchange period: the coupled monolithic step to 1e-6 N for every pantograph."""
    preset = _train(count, spacing)
    mono = MonolithicSolver(preset).run().contact_forces
    co = run_direct_all(preset)
    assert co.shape == mono.shape
    assert np.abs(co - mono).max() < 1e-6
    assert all(np.ptp(mono[:, k]) > 10.0 for k in range(count))    # every pantograph moved the wire


def test_a_pantograph_that_never_reaches_the_line_leaves_the_leading_one_unchanged():
    preset = _train(1, 200.0)
    alone = MonolithicSolver(preset).run()
    far = MonolithicSolver(preset.replace(**{"train.pantographs": 2, "train.spacing": 400.0})).run()
    assert (far.positions[:, 1] < 0.0).all()                 # before the line the whole run
    assert np.abs(far.contact_force - alone.contact_force).max() < 1e-9
    assert np.abs(far.dropper_force - alone.dropper_force).max() < 1e-9
    # the second presses on the rigid wire of the line's start: a constant force
    assert np.ptp(far.contact_forces[:, 1]) < 1e-9 and far.contact_forces[0, 1] > 100.0


def test_identical_pantographs_on_a_quiet_line_see_the_same_line():
    """The second pantograph enters the line after the first has left it and its waves have died
    out (a strongly damped line): it runs the first one's run again, both starting from static
    equilibrium at the line's pinned start; the same statistics over the same section."""
    preset = short_line(spans=6, **{"simulation.speed_kmh": 250.0, "simulation.start_position": 0.0,
                                    "pantograph.static_uplift": 150.0, "catenary.damping.rayleigh_alpha": 10.0})
    length = preset.catenary.line.length
    speed = preset.simulation.speed
    spacing = length + 2.0 * speed                          # 2 s between the first's exit and the second's entry
    two = preset.replace(**{"train.pantographs": 2, "train.spacing": spacing})
    res = MonolithicSolver(two).run()
    assert res.positions[-1, 1] == pytest.approx(length, abs=speed * two.simulation.time_step)
    section = (65.0, length - 65.0)
    lead, trail = (contact_statistics(res.time, res.positions[:, k], res.contact_forces[:, k], section)
                   for k in (0, 1))
    for key in ("mean", "std", "max", "min"):
        assert trail[key] == pytest.approx(lead[key], rel=1e-4), key
    assert lead["std"] > 5.0                                 # a real dynamic response


def test_each_mean_force_balances_its_uplift():
    """Mean contact force of each pantograph = static plus aerodynamic uplift − ground spring term
    k_N·mean(q_N), within 1 %, for two different pantographs; what remains is the change of the
    chain's momentum and of the ground damper's stretch over the run (the time integral of the
    equation of motion), which closes the balance to 0.1 %."""
    base = short_line(spans=10, **{**CASE, "simulation.duration": 6.5, "simulation.start_position": 40.0,
                                   "train.pantographs": 2, "train.spacing": 30.0})
    table = base.to_dict()["pantograph"]
    other = table | {"static_uplift": 150.0, "stiffnesses": [*table["stiffnesses"][:-1], 200.0]}
    preset = base.replace(**{"train.trailing": [other]})
    solver = MonolithicSolver(preset)
    states = []
    res = solver.run(observe=lambda n: states.append([(s.q.copy(), s.v.copy()) for s in solver.pan_steps]))
    duration = preset.duration
    for k, pan in enumerate(solver.pantographs):
        q = np.array([step[k][0] for step in states])
        v = np.array([step[k][1] for step in states])
        p = pan.params
        spring = pan.uplift(preset.simulation.speed_kmh) - p.stiffnesses[-1] * q[:, -1].mean()
        mean = res.contact_forces[:, k].mean()
        momentum = (np.asarray(p.masses) @ (v[-1] - v[0]) + p.dampings[-1] * (q[-1, -1] - q[0, -1])) / duration
        assert mean == pytest.approx(spring, rel=0.01)
        assert mean == pytest.approx(spring - momentum, rel=1e-3)
    assert abs(res.contact_forces[:, 1].mean() - res.contact_forces[:, 0].mean()) > 20.0   # they differ


def _roof_csv(path, preset, amplitude, frequency):
    dt = preset.simulation.time_step
    t = np.arange(0.0, preset.duration + 10 * dt, dt)
    z = amplitude * np.sin(2 * np.pi * frequency * t)
    path.write_text("time_s,displacement_m\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t.tolist(), z.tolist())))
    return str(path)


def test_zero_roof_motion_changes_nothing_and_a_sinusoid_shows_at_its_frequency(tmp_path):
    # 200 km/h, 60 m apart: both pantographs keep contact with and without the roof motion
    preset = _train(2, 60.0, **{"simulation.duration": 3.5, "simulation.start_position": 70.0,
                                "simulation.speed_kmh": 200.0, "pantograph.static_uplift": 120.0})
    plain = MonolithicSolver(preset).run().contact_forces
    zero = preset.replace(**{"train.roof_motion": _roof_csv(tmp_path / "zero.csv", preset, 0.0, 1.0)})
    assert np.abs(MonolithicSolver(zero).run().contact_forces - plain).max() < 1e-12
    frequency = 7.0
    moving = preset.replace(**{"train.roof_motion": _roof_csv(tmp_path / "sine.csv", preset, 0.01, frequency)})
    mono = MonolithicSolver(moving).run().contact_forces
    assert np.abs(run_direct_all(moving) - mono).max() < 1e-6          # the co-simulation takes it alike
    assert (plain > 0).all() and (mono > 0).all()
    dt = preset.simulation.time_step
    freqs = np.fft.rfftfreq(plain.shape[0], dt)
    band = (freqs > 2.0) & (freqs < 20.0)
    for k in range(2):
        # what the roof motion adds to the contact force: a line at its frequency, some newtons,
        # standing well above the band's median (the rest: the droppers' slack events it shifts)
        window = np.hanning(plain.shape[0])
        spectrum = 2.0 * np.abs(np.fft.rfft(window * (mono[:, k] - plain[:, k]))) / window.sum()
        peak = freqs[band][np.argmax(spectrum[band])]
        assert peak == pytest.approx(frequency, abs=0.5)
        assert spectrum[band].max() > 1.0 and spectrum[band].max() > 4.0 * np.median(spectrum[band])


@pytest.mark.parametrize("changes, field", [
    ({"train.pantographs": 5}, "train.pantographs"),
    ({"train.pantographs": 0}, "train.pantographs"),
    ({"train.pantographs": 3, "train.spacing": [100.0]}, "train.spacing"),
    ({"train.pantographs": 2, "train.spacing": -5.0}, "train.spacing"),
    ({"train.pantographs": 2, "train.trailing": [{}, {}]}, "train.trailing"),
    ({"train.roof_motion": ""}, "train.roof_motion"),
])
def test_bad_train_parameters_are_refused_by_name(changes, field):
    with pytest.raises(ParameterError) as err:
        load_preset("seed-350").replace(**changes)
    assert err.value.field.startswith(field)


def test_a_roof_motion_file_is_checked_before_the_run(tmp_path):
    from master.run import check_run
    bad = tmp_path / "roof.csv"
    bad.write_text("time_s,a,b,c\n0,0,0,0\n1,0,0,0\n")
    preset = load_preset("seed-350").replace(**{"train.pantographs": 2, "train.roof_motion": str(bad)})
    with pytest.raises(ParameterError, match="train.roof_motion"):
        check_run(preset)
    with pytest.raises(ParameterError, match="no such file"):
        check_run(preset.replace(**{"train.roof_motion": str(tmp_path / "missing.csv")}))


def test_changes_that_hold_only_together_are_made_in_one_call():
    """``--pantographs 3 --spacing 150`` on a preset of two pantographs with a per-gap list, and a
    longer run that only a shorter train keeps on the line: applied together, in any order."""
    two = load_preset("seed-350").replace(**{"train.pantographs": 2, "train.spacing": [100.0]})
    assert two.replace(**{"train.pantographs": 3, "train.spacing": 150.0}).offsets == (0.0, 150.0, 300.0)
    long = {"simulation.duration": 9.0, "train.pantographs": 1}
    assert two.replace(**long).duration == two.replace(**dict(reversed(long.items()))).duration == 9.0
    with pytest.raises(ParameterError, match="train.spacng"):
        two.replace(**{"train.pantographs": 3, "train.spacng": 150.0})
    with pytest.raises(ParameterError, match=r"train.spacing\[1\]"):
        two.replace(**{"train.pantographs": 3, "train.spacing": [100.0, -2.0]})


def test_statistics_per_pantograph_each_over_its_own_run_over_the_line():
    """A trailing pantograph that enters the line starts up there as the leading one does: its
    default section leaves out the same run-in from the line's start; the uplift at a support
    belongs to the pantograph nearest it at the time (with one pantograph: the whole run)."""
    from master.analysis import analyze
    preset = short_line(spans=8, **{**CASE, "simulation.start_position": 0.0, "simulation.duration": None,
                                    "train.pantographs": 2, "train.spacing": 100.0})
    res = MonolithicSolver(preset).run()
    line = preset.catenary.line
    summary = analyze(res.series(), line.span_length, line.n_spans)
    lead, trail = summary["pantographs"]
    assert lead["analysis_section_m"] == trail["analysis_section_m"] == [3 * line.span_length,
                                                                         line.length - 2 * line.span_length]
    assert summary["uplift_at_support_max"] == lead["uplift_at_support_max"]
    for k, block in enumerate(summary["pantographs"]):
        nearest = np.argmin(np.abs(res.positions[:, :, None] - res.layout.support_x[None, None, :]), axis=1) == k
        inside = (res.layout.support_x >= block["analysis_section_m"][0]) & \
            (res.layout.support_x <= block["analysis_section_m"][1])
        expected = max(res.support_uplift[nearest[:, i], i].max() for i in np.flatnonzero(inside))
        assert block["uplift_at_support_max"] == pytest.approx(expected, rel=1e-12)
        assert [s["uplift_max_per_passage"][k] for s in summary["supports"]] == pytest.approx(
            [res.support_uplift[nearest[:, i], i].max() for i in range(res.layout.support_x.size)], rel=1e-12)
