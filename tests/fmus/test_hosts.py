"""The FMUs in FMI hosts this project did not write, each on one case against the master's matching
ordering over the whole run: fmpy (its API and ``fmpy simulate``), libcosim and ecos on the SSP as
exported, and the container FMU (sequential: Gauss–Seidel; parallel: Jacobi with the forces held).
The case FMUs run with no parameter set at all; the step contract holds (a host's round-off is
accepted, a step that can never succeed stops the host with fmi2Error and the reason)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.helpers import CASE, run_direct, short_line

pytestmark = pytest.mark.fmu

#: a force difference of round-off, relative to the largest force
TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """The case, its case FMUs, its SSP, and the master's Gauss–Seidel and Jacobi-held forces."""
    from master.case_fmus import build_case_fmus
    from master.ssp import export_case
    preset = short_line(**CASE)
    tmp = tmp_path_factory.mktemp("hosts")
    fmus = build_case_fmus(preset, "en50318-2002", tmp / "case", build_dir=tmp / "fmus")
    ssp, how = export_case(preset, "en50318-2002", tmp / "case.ssp", build_dir=tmp / "fmus")
    assert how == "en50318-2002"
    return {"preset": preset, "fmus": fmus, "ssp": ssp, "tmp": tmp, "build": tmp / "fmus",
            "gs": run_direct(preset), "held": run_direct(preset, coupling="jacobi", extrapolate=False)}


def _close(forces, master) -> float:
    forces, master = np.asarray(forces), np.asarray(master)
    assert forces.shape == master.shape and master.std() > 1.0
    return float(np.abs(forces - master).max() / master.max())


def test_case_fmus_validate_with_units_and_the_case_experiment(case):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu
    preset = case["preset"]
    for path in case["fmus"].values():
        assert validate_fmu(str(path)) == [], path
        md = read_model_description(str(path))
        reals = [v for v in md.modelVariables if v.type == "Real"]
        assert reals and all(v.unit for v in reals), path               # every Real has its unit
        assert {u.name for u in md.unitDefinitions} >= {v.unit for v in reals}
        assert md.coSimulation.canHandleVariableCommunicationStepSize is False
        assert float(md.defaultExperiment.stepSize) == preset.simulation.time_step
        assert float(md.defaultExperiment.stopTime) == pytest.approx(preset.duration)
    generic = {p.stem: read_model_description(str(p)).guid for p in case["build"].glob("*.fmu")}
    guids = {name: read_model_description(str(path)).guid for name, path in case["fmus"].items()}
    assert all(guids[name] != generic[name] for name in guids)               # a GUID of the case's own
    cat = {v.name: v for v in read_model_description(str(case["fmus"]["PantocatCatenary"])).modelVariables}
    assert cat["dropper_model"].type == "Enumeration" and cat["dropper_model"].start == "1"     # rod
    assert float(cat["contact_wire_tension"].start) == preset.catenary.contact_wire.tension
    assert cat["speed"].unit == "m/s" and cat["speed"].displayUnit == "km/h"
    assert float(cat["speed"].start) == pytest.approx(preset.simulation.speed)


def test_case_fmus_run_the_case_in_fmpy_with_no_parameter_set(case):
    """The master's Gauss–Seidel loop through fmpy, no parameter set on any FMU: the case FMUs
    carry the case, and give the master's numbers (the generic FMUs with parameters)."""
    from master.cosim import CouplingOptions, FmuCatenary, FmuPantograph, Vehicle, cosimulate
    from master.fmu import FmuInstance
    preset, fmus = case["preset"], case["fmus"]
    sim = preset.simulation
    with FmuInstance(fmus["PantocatCatenary"], "c") as c, FmuInstance(fmus["PantocatPantograph"], "p") as p:
        res = cosimulate(FmuCatenary(c, {}), [FmuPantograph(p, {})], Vehicle.of(preset), duration=preset.duration,
                         options=CouplingOptions().for_time_step(sim.time_step))
        assert not [m for m in c.messages + p.messages if "kernels" in m]
    assert _close(res.contact_force, case["gs"]) < TOLERANCE


@pytest.mark.parametrize("parallel", [False, True], ids=["sequential", "parallel"])
def test_container_runs_in_fmpy_simulate_like_the_master(case, parallel):
    """``fmpy simulate`` of the container FMU with its DefaultExperiment: sequential gives the
    master's Gauss–Seidel, parallel its Jacobi ordering with the forces held."""
    from master.container import export_container
    preset, tmp = case["preset"], case["tmp"]
    fmu = export_container(preset, "en50318-2002", tmp / f"container-{parallel}.fmu", parallel=parallel,
                           build_dir=case["build"])
    out = tmp / f"container-{parallel}.csv"
    h = preset.simulation.time_step
    proc = subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(fmu), "--output-interval",
                           repr(h), "--output-file", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = np.genfromtxt(out, delimiter=",", names=True)
    assert rows["time"][-1] == pytest.approx(preset.duration)           # the case's stop time
    assert _close(rows["contact_force"], case["held" if parallel else "gs"]) < TOLERANCE


def test_ssp_runs_in_ecos_with_its_default_init(case):
    """ecos's default ``init()`` applies no parameter set: the case FMUs inside the SSP carry the case."""
    from tests.hosts import run_ecos_ssp
    preset = case["preset"]
    forces = run_ecos_ssp(case["ssp"], stop_time=preset.duration, step=preset.simulation.time_step)
    assert _close(forces, case["held"]) < TOLERANCE


def test_ssp_runs_in_libcosim_with_the_step_of_its_annotation(case):
    """libcosim takes the fixed step from the SSP's own OSP annotation (no step size given)."""
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    preset = case["preset"]
    execution = CosimExecution.from_ssp_file(ssp_path=str(case["ssp"]))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    name = lambda s: s.decode() if isinstance(s, bytes) else s  # noqa: E731
    index = {name(s.name): s.index for s in execution.slave_infos()}["pantograph"]
    ref = {name(v.name): v.reference for v in execution.slave_variables(index)}["contact_force"]
    forces = []
    for _ in range(int(round(preset.duration / preset.simulation.time_step))):
        assert execution.step()
        forces.append(observer.last_real_values(index, [ref])[0])
    assert _close(forces, case["held"][1:]) < TOLERANCE


def test_fmpy_simulate_ends_on_a_step_the_fmu_cannot_take(case, tmp_path):
    """``fmpy simulate`` with a stop time off the step grid ends at the last whole step (the FMUs
    declare no variable communication step); a communication step that is no multiple of the
    internal step stops it at once with fmi2Error and the reason, instead of retrying forever."""
    fmu = case["fmus"]["PantocatPantograph"]
    h = case["preset"].simulation.time_step
    command = [sys.executable, "-m", "fmpy", "simulate", str(fmu), "--output-file", str(tmp_path / "o.csv")]
    ok = subprocess.run(command + ["--stop-time", repr(20.4 * h), "--output-interval", repr(h)],
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr[-2000:]
    rows = np.genfromtxt(tmp_path / "o.csv", delimiter=",", names=True)
    assert rows["time"][-1] == pytest.approx(20 * h)
    bad = subprocess.run(command + ["--stop-time", repr(20.4 * h), "--output-interval", repr(0.4 * h)],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "status 3" in bad.stderr
    assert "whole number of its internal step" in bad.stdout + bad.stderr
    assert (bad.stdout + bad.stderr).count("refused") < 5                        # once, not in a loop


def test_a_residual_step_of_round_off_is_accepted(case):
    """A host's accumulated time ends with a step of a few 1e-14 s (OMSimulator): nothing to do,
    fmi2OK; a step off the grid by more is fmi2Error, and the instance refuses every later step."""
    from master.errors import FmiStatus
    from master.fmu import FmuError, FmuInstance
    fmu = case["fmus"]["PantocatPantograph"]
    h = case["preset"].simulation.time_step
    with FmuInstance(fmu, "p") as p:
        p.setup({})
        p.do_step(0.0, h)
        p.do_step(h, 2 * h * (1 + 1e-13))                      # two steps, with round-off
        force = p.get_reals(["contact_force"])[0]
        p.do_step(3 * h, 5.5e-14)
        assert p.get_reals(["contact_force"])[0] == force
        with pytest.raises(FmuError) as err:
            p.do_step(3 * h, 0.5 * h)
        assert err.value.status == FmiStatus.ERROR and "whole number" in " ".join(err.value.messages)


def _container(case, parallel: bool = False):
    from master.container import export_container
    path = case["tmp"] / f"container-{parallel}.fmu"
    if not path.exists():
        export_container(case["preset"], "en50318-2002", path, parallel=parallel, build_dir=case["build"])
    return path


def test_ssp_runs_in_omsimulator_as_exported(case, tmp_path):
    """OMSimulator's CLI imports the SSP as exported (its system annotation is there), applies none
    of its String bindings, steps at the SSP's step with accumulated time: the case FMUs inside
    carry the case, and the run is the master's Jacobi ordering with the forces held."""
    from tests.hosts import run_omsimulator_ssp
    preset = case["preset"]
    table = run_omsimulator_ssp(case["ssp"], stop_time=preset.duration, step=preset.simulation.time_step,
                                out=tmp_path / "oms.csv", apply_strings=False)
    time = table["time"]
    # OMSimulator accumulates time: its last step is the round-off left to the stop time (1e-13 s),
    # which the FMUs take as no step; each communication point is the last row of its time
    last = np.append(np.diff(time) > 1e-6 * preset.simulation.time_step, True)
    assert last.sum() < len(time) and time[-1] == pytest.approx(preset.duration)
    assert _close(table["pantocat.pantocat.pantograph.contact_force"][last], case["held"]) < TOLERANCE


def test_container_runs_in_omsimulator_and_fmusim_like_the_master(case, tmp_path):
    """The sequential container FMU alone in OMSimulator and in fmusim (a C host): the master's
    Gauss–Seidel, no parameter set."""
    from tests.hosts import run_fmusim, run_omsimulator_fmu
    preset, fmu = case["preset"], _container(case)
    h = preset.simulation.time_step
    # the container logs its solver's set-up with status error (and goes on)
    oms = run_omsimulator_fmu(fmu, stop_time=preset.duration, step=h, out=tmp_path / "oms.csv",
                              expected_errors={"Solver configure": 1})
    last = np.append(np.diff(oms["time"]) > 1e-6 * h, True)            # as above
    assert _close(oms["model.root.fmu.contact_force"][last], case["gs"]) < TOLERANCE
    c = run_fmusim(fmu, stop_time=preset.duration, output_interval=h, out=tmp_path / "fmusim.csv")
    assert _close(c["contact_force"], case["gs"]) < TOLERANCE


def test_a_container_made_by_the_toolbox_from_the_ssp_runs_the_case(case, tmp_path):
    """``fmucontainer -container case.ssp:STEP`` (its SSP reader applies no parameter binding) makes
    a parallel container of the SSP's case FMUs: ``fmpy simulate`` of it gives the catenary's wire
    height of the master's Jacobi ordering with the forces held."""
    import shutil

    from master.cosim import CouplingOptions, Vehicle, cosimulate, direct_ports
    preset = case["preset"]
    h = preset.simulation.time_step
    shutil.copyfile(case["ssp"], tmp_path / "case.ssp")
    tool = shutil.which("fmucontainer", path=str(Path(sys.executable).parent))
    assert tool, "fmu-manipulation-toolbox's fmucontainer is a dependency"
    made = subprocess.run([tool, "-container", f"case.ssp:{h!r}"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=600)
    assert made.returncode == 0 and (tmp_path / "case.fmu").is_file(), made.stdout[-2000:] + made.stderr[-2000:]
    out = tmp_path / "case.csv"
    proc = subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(tmp_path / "case.fmu"), "--output-interval",
                           repr(h), "--output-file", str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = np.genfromtxt(out, delimiter=",", names=True)
    cat, pans = direct_ports(preset)
    master = cosimulate(cat, pans, Vehicle.of(preset), duration=preset.duration,
                        options=CouplingOptions(coupling="jacobi", extrapolate=False).for_time_step(h)).wire_height
    height = rows["pantocatcatenarywire_height"]             # the toolbox's name of the catenary's output
    assert height.shape == master.shape and master.std() > 1e-3
    assert np.abs(height - master).max() < 1e-9


def test_the_ssd_validates_against_the_ssp_schema_with_its_annotations(case):
    """The SystemStructure.ssd as exported: valid SSP 1.0 (fmpy's copy of the schema), with
    OMSimulator's system annotation, libcosim's fixed step and a unit on every connector."""
    import zipfile

    import fmpy.ssp
    from lxml import etree
    schema_dir = Path(fmpy.ssp.__file__).parent / "schema"
    schema = etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureDescription.xsd")))
    ssd = etree.fromstring(zipfile.ZipFile(case["ssp"]).read("SystemStructure.ssd"))
    assert schema.validate(ssd), schema.error_log
    h = repr(case["preset"].simulation.time_step)
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
          "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
    assert ssd.find("ssd:System/ssd:Annotations//oms:FixedStepMaster", ns).get("stepSize") == h
    assert ssd.find("ssd:DefaultExperiment//osp:FixedStepAlgorithm", ns).get("baseStepSize") == h
    reals = ssd.findall(".//ssd:Connector/ssc:Real", ns)
    units = {u.get("name") for u in ssd.findall("ssd:Units/ssc:Unit", ns)}
    assert reals and all(r.get("unit") in units for r in reals)
