"""The FMUs through fmpy: validation, each FMU alone against analytic or core results, state
save/restore, several instances, refused inputs, and the coupled co-simulation against the
monolithic solver."""
import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from scipy.linalg import expm

from master.cosim import CouplingOptions, FmuCatenary, FmuPantograph, Vehicle, cosimulate, fmu_parameters
from master.fmu import FmuError, FmuInstance, build_fmus
from models.catenary.model import CatenaryModel
from models.catenary.reference import newton_piecewise
from models.coupling.monolithic import MonolithicSolver
from models.interface import BaseMotion, CatenaryInputs, PantographInputs, WireSignals
from models.pantograph.model import PantographModel
from tests.helpers import CASE, ROOT, short_line

pytestmark = pytest.mark.fmu


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_fmus(tmp_path_factory.mktemp("fmus"), force=True)


def _preset_file(tmp_path, preset, name="line.toml"):
    path = tmp_path / name
    path.write_text(preset.to_toml())
    return path


def test_fmus_validate(fmus):
    from fmpy.validation import validate_fmu
    for path in fmus.values():
        assert validate_fmu(str(path)) == [], path


def test_outputs_declare_no_direct_feedthrough(fmus):
    from fmpy import read_model_description
    for path in fmus.values():
        md = read_model_description(str(path))
        assert md.outputs and all(u.dependencies == [] for u in md.outputs)


def test_catenary_fmu_settles_on_the_static_solution(fmus, tmp_path):
    """A constant upward force at a fixed point, near-critical mass damping of the slowest modes: the
    wire settles where the core's static solver puts it (droppers slackening included)."""
    preset = short_line()
    position, force = 100.0, 400.0
    path = _preset_file(tmp_path, preset)
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        fmu.setup({"preset": str(path), "static_start": False,
                   "overrides": f"catenary.damping.rayleigh_alpha = 12.0\nsimulation.start_position = {position}"},
                  {"position": position, "speed": 0.0})
        fmu.set(contact_force=force)
        h = preset.simulation.time_step
        for n in range(8000):
            fmu.do_step(n * h, h)
        height = fmu.get_reals(["wire_height"])[0]
    model = CatenaryModel(preset.catenary)
    bl = model.bilinear
    x, lam, _ = newton_piecewise(model, model.K, np.zeros(model.n_dof), bl.stiffness, bl.static_force.copy(),
                                 1.0, [(position, lambda z: (force, 0.0))])
    expected = model.static_height(position)[0] + model.wire_displacement(x, position)[0]
    assert np.count_nonzero(lam) > 0          # the force is large enough to slacken droppers
    assert height == pytest.approx(expected, abs=2e-5)


def test_catenary_fmu_static_start_matches_core(fmus, tmp_path):
    preset = short_line(**{"simulation.start_position": 95.0})
    path = _preset_file(tmp_path, preset)
    solver = MonolithicSolver(preset)
    solver.start()
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        fmu.setup(fmu_parameters(preset, str(path))[0], {"position": 95.0, "speed": preset.simulation.speed})
        height = fmu.get_reals(["wire_height"])[0]
    assert height == pytest.approx(solver.cat_step.wire_height(95.0), abs=1e-12)


def _pantograph_free_response(fmus, tmp_path, preset, steps):
    """Static start pressed to a wire at height 0, then the wire is taken away: free response."""
    path = _preset_file(tmp_path, preset, "pan.toml")
    h = preset.simulation.time_step
    with FmuInstance(fmus["PantocatPantograph"], "pan") as fmu:
        fmu.setup({"preset": str(path)}, {"wire_height": 0.0, "speed": preset.simulation.speed})
        force0 = fmu.get_reals(["contact_force"])[0]
        fmu.set(wire_height=100.0, predicted_height=100.0, wire_compliance=0.0)
        heads = [fmu.get_reals(["head_height"])[0]]
        for n in range(steps):
            fmu.do_step(n * h, h)
            heads.append(fmu.get_reals(["head_height"])[0])
            assert fmu.get_reals(["contact_force"])[0] == 0.0
    return force0, np.array(heads)


def test_pantograph_fmu_free_response_matches_analytic_solution(fmus, tmp_path):
    preset = short_line()
    steps = 2000
    force0, heads = _pantograph_free_response(fmus, tmp_path, preset, steps)
    pan = PantographModel(preset.pantograph)
    load = pan.load(pan.uplift(preset.simulation.speed_kmh))
    q_free, dq = pan.static_response(load)
    assert force0 == pytest.approx(preset.pantograph.contact_stiffness * (q_free[0] + dq[0] * force0), rel=1e-9)
    # exact solution of M q'' + C q' + K q = f from the static state with contact, contact removed
    n = pan.n
    a = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(pan.M, pan.K), -np.linalg.solve(pan.M, pan.C)]])
    q0 = q_free + dq * force0
    y0 = np.concatenate([q0 - q_free, np.zeros(n)])
    h = preset.simulation.time_step
    t = h * np.arange(steps + 1)
    exact = np.array([(expm(a * ti) @ y0)[0] + q_free[0] for ti in t[::100]])
    amplitude = np.abs(heads - q_free[0]).max()
    assert np.abs(heads[::100] - exact).max() < 2e-3 * amplitude


def test_fmu_state_restore_replays_bit_identically(fmus, tmp_path):
    preset = short_line(**{"simulation.start_position": 70.0, "pantograph.static_uplift": 250.0})
    path = _preset_file(tmp_path, preset)
    h = preset.simulation.time_step
    with FmuInstance(fmus["PantocatCatenary"], "cat") as c, FmuInstance(fmus["PantocatPantograph"], "pan") as p:
        cat_par, pan_par = fmu_parameters(preset, str(path))
        cat, pan = FmuCatenary(c, cat_par), FmuPantograph(p, pan_par[0])
        vehicle = Vehicle(70.0, preset.simulation.speed)
        base = BaseMotion(0.0, 0.0)
        cat.initialize([70.0], vehicle.speed)
        pan.initialize(PantographInputs.of(cat.outputs()[0], base, vehicle.speed))

        def advance(n0, count):
            out = []
            for n in range(n0, n0 + count):
                pan.step(n * h, h, PantographInputs.of(cat.outputs()[0], base, vehicle.speed))
                f = pan.outputs().contact_force
                cat.step(n * h, h, [CatenaryInputs(vehicle.position(n * h), vehicle.speed, f)])
                out.append((f, *cat.outputs()[0], *c.get_reals(["dropper_force_3"])))
            return out

        advance(0, 100)
        saved = (cat.get_state(), pan.get_state())
        first = advance(100, 150)
        cat.set_state(saved[0])
        pan.set_state(saved[1])
        second = advance(100, 150)
    assert first == second


def test_two_instances_of_each_fmu_in_one_process(fmus, tmp_path):
    results = []
    presets = [short_line(**{"simulation.speed_kmh": v, "simulation.start_position": 60.0, "simulation.duration": 0.4})
               for v in (200.0, 300.0)]
    instances = [FmuInstance(fmus[name], f"{name}-{i}") for i in range(2)
                 for name in ("PantocatCatenary", "PantocatPantograph")]
    for inst in instances:
        inst.__enter__()
    try:
        for i, preset in enumerate(presets):
            path = _preset_file(tmp_path, preset, f"p{i}.toml")
            cat_par, pan_par = fmu_parameters(preset, str(path))
            cat = FmuCatenary(instances[2 * i], cat_par)
            pan = FmuPantograph(instances[2 * i + 1], pan_par[0])
            sim = preset.simulation
            res = cosimulate(cat, [pan], Vehicle(sim.start_position, sim.speed), duration=preset.duration,
                             options=CouplingOptions().for_time_step(sim.time_step))
            results.append(res.contact_force)
    finally:
        for inst in instances:
            inst.close()
    for preset, force in zip(presets, results):
        mono = MonolithicSolver(preset).run().contact_force
        assert np.abs(force - mono).max() < 1e-6 * mono.max()


def test_bad_input_is_refused_with_a_logged_error_and_the_instance_survives(fmus, tmp_path):
    preset = short_line()
    path = _preset_file(tmp_path, preset)
    h = preset.simulation.time_step
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        fmu.setup({"preset": str(path), "overrides": "simulation.start_position = 50.0"},
                  {"position": 50.0, "speed": 0.0})
        fmu.set(contact_force=120.0)
        state = fmu.get_state()
        fmu.set(position=1.0e4)
        with pytest.raises(FmuError) as err:
            fmu.do_step(0.0, h)
        assert err.value.status == 2                                  # fmi2Discard
        assert any("position" in m and "10000" in m for m in fmu.messages)
        fmu.set_state(state)                                          # rollback works after a refusal
        fmu.set(position=50.0)
        fmu.do_step(0.0, h)                                           # and the instance steps on
        assert np.isfinite(fmu.get_reals(["wire_height"])[0])


def test_bad_parameter_is_refused(fmus, tmp_path):
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"preset": "no-such-preset"}, {"position": 0.0, "speed": 0.0})
        assert "no-such-preset" in str(err.value)
    with FmuInstance(fmus["PantocatPantograph"], "pan") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"overrides": "pantograph.masses = [7.2, -1, 5.8]"}, {"wire_height": 0.0})
        assert "masses[1]" in str(err.value)
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"overrides": "catenary.contact_wire.tensoin = 27000.0"}, {"position": 0.0, "speed": 0.0})
        assert "catenary.contact_wire.tensoin" in str(err.value) and "unknown parameter" in str(err.value)
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"static_start": True, "head_free_height": 0.2}, {"position": 0.0, "speed": 0.0})
        assert "contact_stiffness" in str(err.value)       # a head given in part (all three 0: the preset's)


FATAL_SLAVE = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

class RaisingSlave(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        raise RuntimeError("boom")
'''

FATAL_HOST = '''
import sys
sys.path.insert(0, {root!r})
from master.fmu import FmuError, FmuInstance
with FmuInstance({fmu!r}, "x") as inst:
    inst.setup({{}})
    try:
        inst.do_step(0.0, 0.1)
    except FmuError as err:
        print("status", err.status, "fatal", inst.fatal)
print("closed cleanly")
'''


def test_fatal_slave_is_not_called_again(tmp_path):
    """A slave that raises is fmi2Fatal: the host stops calling it and the process survives."""
    script = tmp_path / "raising_slave.py"
    script.write_text(FATAL_SLAVE)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(tmp_path)],
                   check=True, capture_output=True, cwd=tmp_path)
    host = textwrap.dedent(FATAL_HOST.format(root=str(ROOT), fmu=str(tmp_path / "RaisingSlave.fmu")))
    proc = subprocess.run([sys.executable, "-c", host], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "fatal True" in proc.stdout and "closed cleanly" in proc.stdout


@pytest.mark.parametrize("coupling, tolerance", [("gauss-seidel", 1e-6), ("jacobi", None)])
def test_cosimulation_default_exchange_matches_monolithic(fmus, tmp_path, coupling, tolerance):
    """The default exchange period (one internal step) with the implicit contact: the mean within
    0.5 %, σ within 2 %, max within 3 % of the monolithic run (Gauss–Seidel agrees to round-off)."""
    preset = short_line(spans=6, **{"simulation.speed_kmh": 300.0, "simulation.start_position": 60.0,
                                    "simulation.duration": 2.5})
    path = _preset_file(tmp_path, preset)
    sim = preset.simulation
    with FmuInstance(fmus["PantocatCatenary"], "cat") as c, FmuInstance(fmus["PantocatPantograph"], "pan") as p:
        cat_par, pan_par = fmu_parameters(preset, str(path))
        res = cosimulate(FmuCatenary(c, cat_par), [FmuPantograph(p, pan_par[0])],
                         Vehicle(sim.start_position, sim.speed), duration=preset.duration,
                         options=CouplingOptions(coupling=coupling).for_time_step(sim.time_step))
    mono = MonolithicSolver(preset).run().contact_force
    f = res.contact_force
    assert f.mean() == pytest.approx(mono.mean(), rel=0.005)
    assert f.std() == pytest.approx(mono.std(), rel=0.02)
    assert f.max() == pytest.approx(mono.max(), rel=0.03)
    if tolerance:
        assert np.abs(f - mono).max() < tolerance * mono.max()


@pytest.mark.parametrize("count, spacing", [(2, 25.0), (3, 20.0)])
def test_several_pantographs_through_the_fmus_match_monolithic(fmus, tmp_path, count, spacing):
    """One pantograph FMU instance per pantograph on its own contact port of the catenary FMU, the
    trailing one given its own table (index parameter): Gauss–Seidel at the default exchange period
    reproduces the monolithic solver to 1e-6 N for every pantograph."""
    base = short_line(spans=6, **{"simulation.speed_kmh": 300.0, "simulation.start_position": 60.0,
                                  "simulation.duration": 1.0, "train.pantographs": count, "train.spacing": spacing})
    table = base.to_dict()["pantograph"]
    preset = base.replace(**{"train.trailing": [table | {"static_uplift": 100.0 + 20.0 * k} for k in range(count - 1)]})
    path = _preset_file(tmp_path, preset)
    sim = preset.simulation
    cat_par, pan_pars = fmu_parameters(preset, str(path))
    assert [p.get("index", 1) for p in pan_pars] == list(range(1, count + 1))
    names = ["cat"] + [f"pan{k}" for k in range(count)]
    files = [fmus["PantocatCatenary"]] + [fmus["PantocatPantograph"]] * count
    instances = [FmuInstance(f, n) for f, n in zip(files, names)]
    try:
        for inst in instances:
            inst.__enter__()
        res = cosimulate(FmuCatenary(instances[0], cat_par, count),
                         [FmuPantograph(inst, par) for inst, par in zip(instances[1:], pan_pars)],
                         Vehicle.of(preset), duration=preset.duration,
                         options=CouplingOptions().for_time_step(sim.time_step))
    finally:
        for inst in instances:
            inst.close()
    mono = MonolithicSolver(preset).run().contact_forces
    assert res.contact_forces.shape == mono.shape
    assert np.abs(res.contact_forces - mono).max() < 1e-6
    assert np.ptp(mono.mean(axis=0)) > 10.0                  # the pantographs differ


def test_serialized_state_restores_the_catenary(fmus, tmp_path):
    preset = short_line(**{"simulation.start_position": 70.0})
    path = _preset_file(tmp_path, preset)
    h = preset.simulation.time_step
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        fmu.setup(fmu_parameters(preset, str(path))[0], {"position": 70.0, "speed": 20.0})
        fmu.set(contact_force=150.0)
        for n in range(20):
            fmu.set(position=70.0 + 20.0 * n * h)
            fmu.do_step(n * h, h)
        blob = fmu.slave.serializeFMUstate(fmu.get_state())
        assert isinstance(blob, bytes) and len(blob) > 1000
        before = fmu.get_reals(["wire_height", "predicted_height"])
        for n in range(20, 40):
            fmu.set(position=70.0 + 20.0 * n * h)
            fmu.do_step(n * h, h)
        assert abs(fmu.get_reals(["wire_height"])[0] - before[0]) > 1e-9    # the wire has moved on
        fmu.set_state(fmu.slave.deSerializeFMUstate(blob))
        assert fmu.get_reals(["wire_height", "predicted_height"]) == before


def test_fmi_misuse_is_refused_with_a_logged_error(fmus, tmp_path):
    """FMI 2.0 says what a step may be: a contact force out of range, a jump of the communication
    point are refused (fmi2Discard) with a logged message, a step after terminate and a speed that
    is not a number (fmi2Error)."""
    preset = short_line(**{"simulation.start_position": 50.0})
    path = _preset_file(tmp_path, preset)
    h = preset.simulation.time_step
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        fmu.setup({"preset": str(path)}, {"position": 50.0, "speed": 0.0})
        for force in (-500.0, 1e9, 1e300):
            fmu.set(contact_force=force)
            with pytest.raises(FmuError) as err:
                fmu.do_step(0.0, h)
            assert err.value.status == 2 and "contact_force" in fmu.messages[-1]
        fmu.set(contact_force=120.0)
        with pytest.raises(FmuError):
            fmu.do_step(3.0, h)                                   # the instance is at 0 s
        assert "communication point" in fmu.messages[-1]
        fmu.do_step(0.0, h)
        fmu.slave.terminate()
        fmu._terminated = True
        with pytest.raises(FmuError):
            fmu.do_step(h, h)
        assert "terminate" in fmu.messages[-1]
    with FmuInstance(fmus["PantocatVehicle"], "veh") as fmu:
        with pytest.raises(FmuError) as err:                      # refused when set
            fmu.setup({"start_position": 0.0, "speed": float("nan")})
        assert err.value.status == 3 and "speed" in fmu.messages[-1]


def test_fmus_declare_a_default_experiment(fmus):
    from fmpy import read_model_description

    from models.presets import load_preset
    default = load_preset("seed-350")
    for name in ("PantocatCatenary", "PantocatPantograph"):
        experiment = read_model_description(str(fmus[name])).defaultExperiment
        assert float(experiment.stepSize) == default.simulation.time_step
        assert float(experiment.stopTime) == default.duration


HOST_WITH_MODELS = '''
import sys
sys.path.insert(0, {fake!r})
import models                                   # the host's own package of that common name
assert models.HOSTS_OWN
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
for i in range(2):                              # a new extraction for each instance, removed after it
    md = read_model_description({fmu!r})
    folder = extract({fmu!r})
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="cat")
    fmu.instantiate()
    vr = {{v.name: v.valueReference for v in md.modelVariables}}
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setString([vr["preset"]], ["en50318-2002"])
    fmu.exitInitializationMode()
    fmu.setReal([vr["contact_force"]], [100.0])
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=5e-4)
    print("wire", fmu.getReal([vr["wire_height"]])[0])
    fmu.terminate()
    fmu.freeInstance()
    import shutil
    shutil.rmtree(folder)
print("models is still the host's:", models.HOSTS_OWN)
'''


def test_fmus_run_in_a_host_with_its_own_models_package(fmus, tmp_path):
    """The physics package is bundled as pantocat_models: a host that has imported a package named
    ``models`` runs the catenary FMU, twice, each instance from its own extraction."""
    fake = tmp_path / "host"
    (fake / "models").mkdir(parents=True)
    (fake / "models" / "__init__.py").write_text("HOSTS_OWN = True\n")
    code = HOST_WITH_MODELS.format(fake=str(fake), fmu=str(fmus["PantocatCatenary"]))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          env={"PATH": "/usr/bin:/bin"}, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    heights = [float(line.split()[1]) for line in proc.stdout.splitlines() if line.startswith("wire")]
    assert len(heights) == 2 and heights[0] == heights[1] and np.isfinite(heights[0])
    assert "models is still the host's: True" in proc.stdout


def test_the_vehicle_fmu_restores_its_time_with_its_state(fmus):
    """The vehicle's outputs follow from the time of the communication point: a state saved at
    t = 1 s and restored after a step to 2 s gives the positions of 1 s again."""
    with FmuInstance(fmus["PantocatVehicle"], "veh") as fmu:
        fmu.setup({"start_position": 100.0, "speed": 10.0, "pantographs": 2, "offset_2": 50.0})
        assert fmu.get_reals(["position", "position_2"]) == [100.0, 50.0]      # already during initialization
        fmu.do_step(0.0, 1.0)
        saved = fmu.get_state()
        fmu.do_step(1.0, 1.0)
        assert fmu.get_reals(["position", "position_2"]) == [120.0, 70.0]
        fmu.set_state(saved)
        assert fmu.get_reals(["position", "position_2"]) == [110.0, 60.0]


def test_an_unequal_irregular_stitched_line_through_the_fmus_matches_monolithic(fmus, tmp_path):
    """A stitched line of unequal spans with their own droppers, encumbrances and contact-wire
    heights, its contact wire deviated by a sinusoid: the FMUs read it from the preset file and
    Gauss–Seidel reproduces the monolithic solver to 1e-6 N."""
    from tests.core.test_spans import HEIGHTS, SPANS
    from tests.core.test_stitch import STITCH_WIRE
    preset = short_line(spans=6, **{**SPANS, "simulation.speed_kmh": 300.0, "simulation.start_position": 60.0,
                                    "simulation.duration": 1.0, "catenary.stitch_wire": STITCH_WIRE,
                                    "catenary.line.contact_wire_heights": HEIGHTS,
                                    "catenary.line.irregularity": {"sinusoids": [[35.0, 0.003, 0.5]]}})
    path = _preset_file(tmp_path, preset)
    sim = preset.simulation
    with FmuInstance(fmus["PantocatCatenary"], "cat") as c, FmuInstance(fmus["PantocatPantograph"], "pan") as p:
        cat_par, pan_par = fmu_parameters(preset, str(path))
        res = cosimulate(FmuCatenary(c, cat_par), [FmuPantograph(p, pan_par[0])], Vehicle.of(preset),
                         duration=preset.duration, options=CouplingOptions().for_time_step(sim.time_step))
    mono = MonolithicSolver(preset).run().contact_force
    assert np.abs(res.contact_force - mono).max() < 1e-6


HOST_WITHOUT_NUMBA = '''
import sys
sys.modules["numba"] = None                     # numba missing in this host: `import numba` fails
try:
    import numba
except ImportError:
    print("numba import fails")
from master.fmu import FmuInstance
with FmuInstance({fmu!r}, "cat") as fmu:
    fmu.call("setupExperiment", fmu.slave.setupExperiment, None, 0.0)
    fmu.call("enterInitializationMode", fmu.slave.enterInitializationMode)
    fmu.set(preset="en50318-2002", overrides="simulation.start_position = 50.0", position=50.0)
    print("exitInitializationMode", fmu.slave.fmi2ExitInitializationMode(fmu.slave.component))
    fmu.set(contact_force=100.0)
    fmu.do_step(0.0, 5e-4)
    print("wire", fmu.get_reals(["wire_height"])[0])
    for message in fmu.messages:
        print("message", message)
'''


def test_the_catenary_fmu_without_numba_logs_it_and_steps(fmus, tmp_path):
    """Where numba cannot be imported (an import of it fails, as in a Python without it), the
    catenary FMU says so through the FMI logger as information (status OK: fmusim and
    fmu-manipulation-toolbox containers stop on a warning) and runs the numpy step:
    fmi2ExitInitializationMode returns fmi2OK."""
    code = HOST_WITHOUT_NUMBA.format(fmu=str(fmus["PantocatCatenary"]))
    env = {k: v for k, v in os.environ.items() if k != "PANTOCAT_NUMBA"}       # numba not switched off: missing
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT,
                          env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert "numba import fails" in lines
    assert "exitInitializationMode 0" in lines, proc.stdout[-2000:]
    assert any(line.startswith("wire") and np.isfinite(float(line.split()[1])) for line in lines)
    told = [line for line in lines if line.startswith("message") and "numpy step" in line]
    assert told and "[0]" in told[0] and "numba" in told[0], proc.stdout[-2000:]
    assert not any(line.startswith("message [1]") for line in lines), proc.stdout[-2000:]


def _master_run(fmus, preset, catenary: dict, pantograph: dict):
    """The contact force of a Gauss–Seidel run through the FMUs with these parameters."""
    sim = preset.simulation
    with FmuInstance(fmus["PantocatCatenary"], "c") as c, FmuInstance(fmus["PantocatPantograph"], "p") as p:
        res = cosimulate(FmuCatenary(c, catenary), [FmuPantograph(p, pantograph)],
                         Vehicle(sim.start_position, sim.speed), duration=preset.duration,
                         options=CouplingOptions().for_time_step(sim.time_step))
    return res.contact_force


def test_typed_case_parameters_change_the_case_like_overrides(fmus, tmp_path):
    """The dropper model (an enumeration), the tensions and the static uplift as typed FMU
    parameters give the run of the same change made by overrides; the catenary's static start
    from the preset's heads (head parameters 0) is the one the master computes."""
    base = short_line(**{**CASE, "simulation.duration": 0.2})
    path = _preset_file(tmp_path, base)
    changed = base.replace(**{"simulation.dropper_model": "beam", "catenary.contact_wire.tension": 22000.0,
                              "catenary.messenger_wire.tension": 15000.0, "pantograph.static_uplift": 180.0})
    cat_par, pan_par = fmu_parameters(changed, str(path), overrides=changed.overrides_from(base))
    by_overrides = _master_run(fmus, changed, cat_par, pan_par[0])
    typed_cat = {"preset": str(path), "static_start": True, "dropper_model": 2, "contact_wire_tension": 22000.0,
                 "messenger_wire_tension": 15000.0, "static_uplift": 180.0}       # heads from the preset
    by_typed = _master_run(fmus, changed, typed_cat, {"preset": str(path), "static_uplift": 180.0})
    assert np.abs(by_typed - by_overrides).max() < 1e-9 * by_overrides.max()
    base_cat, base_pan = fmu_parameters(base, str(path))
    assert np.abs(by_typed - _master_run(fmus, base, base_cat, base_pan[0])).max() > 1.0    # a change it is


def test_bad_typed_parameters_are_refused_naming_them(fmus):
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"contact_wire_tension": -5.0}, {"position": 0.0, "speed": 0.0})
        assert "contact_wire_tension (catenary.contact_wire.tension) = -5.0" in str(err.value)
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"dropper_model": 7}, {"position": 0.0, "speed": 0.0})
        assert "dropper_model = 7: choose from 0 (preset), 1 (rod), 2 (beam), 3 (spring)" in str(err.value)
    with FmuInstance(fmus["PantocatPantograph"], "pan") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"static_uplift": -1.0}, {"wire_height": 0.0})
        assert "static_uplift" in str(err.value)


# ---- edges of the FMI contract ---------------------------------------------------------------

def test_inputs_on_an_unused_contact_port_are_refused(fmus, tmp_path):
    """With one pantograph, a non-zero input of contact port 2 (or 3, 4) set after initialization
    is fmi2Error with the reason (the variable, the ports used), and is not kept; its start value 0
    (which hosts write to every input) is accepted; the instance steps on. One set before the
    count is known is refused by fmi2ExitInitializationMode. With two pantographs port 2 takes
    any value."""
    preset = short_line(**{"simulation.start_position": 50.0})
    path = _preset_file(tmp_path, preset)
    h = preset.simulation.time_step
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        fmu.setup({"preset": str(path)}, {"position": 50.0, "position_2": 0.0, "contact_force_4": 0.0})
        for name, value in (("contact_force_2", 100.0), ("position_2", 30.0), ("position_4", -1.0)):
            with pytest.raises(FmuError) as err:
                fmu.set(**{name: value})
            assert err.value.status == 3
            assert f"{name} = {value!r} refused" in fmu.messages[-1]
            assert "uses 1 of its 4 contact ports" in fmu.messages[-1] and "pantographs = 0" in fmu.messages[-1]
        assert fmu.get_reals(["contact_force_2", "position_2"]) == [0.0, 0.0]     # not kept
        fmu.set(position_2=0.0, contact_force_2=0.0, contact_force=120.0)          # the start value: accepted
        fmu.do_step(0.0, h)
        assert np.isfinite(fmu.get_reals(["wire_height"])[0])
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"preset": str(path)}, {"position": 50.0, "contact_force_3": 5.0})
        assert err.value.status == 3
        assert "contact_force_3 = 5.0 set on contact ports not used" in " ".join(fmu.messages)
    two = short_line(**{"simulation.start_position": 60.0, "train.pantographs": 2, "train.spacing": 30.0})
    path2 = _preset_file(tmp_path, two, "two.toml")
    with FmuInstance(fmus["PantocatCatenary"], "cat") as fmu:
        fmu.setup({"preset": str(path2)}, {"position": 60.0, "position_2": 30.0})
        fmu.set(position_2=30.0, contact_force_2=100.0, contact_force=100.0)
        fmu.do_step(0.0, h)
        with pytest.raises(FmuError):
            fmu.set(position_3=10.0)
        assert "uses 2 of its 4 contact ports" in fmu.messages[-1]


def _setup_at(fmu, start_time, parameters, inputs=None):
    """setupExperiment at ``start_time``, then the parameters and inputs, initialization."""
    fmu.call("setupExperiment", fmu.slave.setupExperiment, None, start_time)
    fmu.call("enterInitializationMode", fmu.slave.enterInitializationMode)
    fmu.set(**parameters, **(inputs or {}))
    fmu.call("exitInitializationMode", fmu.slave.exitInitializationMode)


def test_an_experiment_that_starts_at_10_s_steps_from_10_s(fmus, tmp_path):
    """fmi2SetupExperiment(startTime = 10 s): communication points are measured from the start time,
    so the catenary and the pantograph step from 10 s exactly as they step from 0 otherwise (a
    point of 0 s is then refused), and the vehicle is at its start position at 10 s. A start time
    that is not a number, or a stop time before it, is refused with fmi2Error."""
    preset = short_line(**{"simulation.start_position": 50.0})
    path = _preset_file(tmp_path, preset)
    h = preset.simulation.time_step
    runs = {}
    for t0 in (0.0, 10.0):
        with FmuInstance(fmus["PantocatCatenary"], "cat") as c, FmuInstance(fmus["PantocatPantograph"], "pan") as p:
            _setup_at(c, t0, {"preset": str(path)}, {"position": 50.0, "speed": 20.0})
            wire = dict(zip(WireSignals._fields, c.get_reals(list(WireSignals._fields))))
            _setup_at(p, t0, {"preset": str(path)}, {**wire, "speed": 20.0})
            rows = []
            for n in range(40):                          # Gauss–Seidel: the pantograph, then the catenary
                t = t0 + n * h
                p.set(**dict(zip(WireSignals._fields, c.get_reals(list(WireSignals._fields)))))
                p.do_step(t, h)
                c.set(position=50.0 + 20.0 * n * h, contact_force=p.get_reals(["contact_force"])[0])
                c.do_step(t, h)
                rows.append(c.get_reals(["wire_height"]) + p.get_reals(["contact_force", "head_height"]))
            runs[t0] = rows
            if t0:
                with pytest.raises(FmuError) as err:
                    c.do_step(0.0, h)
                assert err.value.status == 2 and "communication point 0.0 s" in c.messages[-1]
    assert runs[10.0] == runs[0.0]
    assert 50.0 < np.mean([r[1] for r in runs[0.0]]) < 500.0              # a pressed pantograph
    with FmuInstance(fmus["PantocatVehicle"], "veh") as v:
        _setup_at(v, 10.0, {"start_position": 100.0, "speed": 10.0, "pantographs": 2, "offset_2": 50.0})
        assert v.get_reals(["position", "position_2"]) == [100.0, 50.0]
        v.do_step(10.0, 1.0)
        assert v.get_reals(["position", "position_2"]) == [110.0, 60.0]
    for unit in ("PantocatCatenary", "PantocatVehicle"):
        for start, stop in ((float("nan"), None), (10.0, 5.0)):
            with FmuInstance(fmus[unit], "x") as fmu:
                with pytest.raises(FmuError) as err:
                    fmu.call("setupExperiment", fmu.slave.setupExperiment, None, start, stop)
                assert err.value.status == 3 and "fmi2SetupExperiment" in fmu.messages[-1]


@pytest.mark.parametrize("parameters, expected", [
    ({"start_position": -1e6}, "start_position = -1000000.0: must be >= 0"),
    ({"start_position": 1e9}, "start_position = 1000000000.0: outside the plausible range"),
    ({"speed": -100.0}, "speed = -100.0: must be >= 0"),
    ({"speed": 300.0}, "speed = 300.0: outside the plausible range 0–277.778 m/s (1000 km/h)"),
    ({"pantographs": 2, "offset_2": -5.0}, "offset_2 = -5.0: must be >= 0"),
    ({"pantographs": 3, "offset_3": 2e4}, "offset_3 = 20000.0: outside the plausible range 0–10000 m"),
])
def test_the_vehicle_fmu_refuses_implausible_parameters(fmus, parameters, expected):
    """Checked at initialization like a preset's: fmi2Error from fmi2ExitInitializationMode, the
    parameter and its value named; a valid set initializes."""
    with FmuInstance(fmus["PantocatVehicle"], "veh") as fmu:
        with pytest.raises(FmuError) as err:
            fmu.setup({"start_position": 10.0, "speed": 20.0, **parameters})
        assert err.value.status == 3 and expected in " ".join(fmu.messages), fmu.messages
    with FmuInstance(fmus["PantocatVehicle"], "veh") as fmu:
        fmu.setup({"start_position": 10.0, "speed": 0.0, "pantographs": 4, "offset_2": 20.0, "offset_3": 40.0,
                   "offset_4": 60.0})
        assert fmu.get_reals(["position_4"]) == [-50.0]


TWO_EXTRACTIONS = '''
import json, shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu, folders, preset, order = sys.argv[1], sys.argv[2:4], sys.argv[4], sys.argv[5]
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
def instance(folder, name):
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu, unzipdir=folder),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    return slave
first = instance(folders[0], "first")                   # imports as little as it can: instantiated only
second = instance(folders[1], "second") if order == "together" else None
first.freeInstance()
shutil.rmtree(folders[0])
if second is None:
    second = instance(folders[1], "second")
second.setupExperiment(startTime=0.0)
second.enterInitializationMode()
second.setString([vr["preset"], vr["overrides"]], [preset, "simulation.start_position = 50.0"])
second.setReal([vr["position"]], [50.0])
second.exitInitializationMode()
heights = []
for n in range(5):
    second.setReal([vr["contact_force"]], [100.0])
    second.doStep(n * 5e-4, 5e-4)
    heights.append(second.getReal([vr["wire_height"]])[0])
second.terminate()
second.freeInstance()
print(json.dumps(heights))
'''


@pytest.mark.parametrize("order", ["together", "one after the other"])
def test_a_second_extraction_runs_after_the_first_is_removed(fmus, tmp_path, order):
    """Two instances of the catenary FMU, each from its own extraction, in one fresh Python: the
    first only instantiated (the bundled package imported from its folder, its submodules not yet),
    then freed and its folder removed; the second (instantiated before or after that) initializes
    from a shipped preset by name and steps: the package reaches its own folder."""
    preset = short_line(**{"simulation.start_position": 50.0})
    path = _preset_file(tmp_path, preset)
    for name in ("en50318-2002", str(path)):
        folders = [tmp_path / "a", tmp_path / "b"]
        proc = subprocess.run([sys.executable, "-c", TWO_EXTRACTIONS, str(fmus["PantocatCatenary"]),
                               *map(str, folders), name, order],
                              capture_output=True, text=True, timeout=300, cwd=tmp_path,
                              env={"PATH": os.environ.get("PATH", "/usr/bin:/bin")})
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
        heights = np.array(json.loads(proc.stdout.strip().splitlines()[-1]))
        assert heights.shape == (5,) and np.all(np.isfinite(heights)) and np.any(heights != 0.0)
        assert not folders[0].exists()
        shutil.rmtree(folders[1], ignore_errors=True)
