"""The third-party FMI hosts of the tests (tests/hosts.py): fmusim and OMSimulator are there (in
CI they must be), run, and run this project's pantograph FMU against a rigid wire as fmpy does."""
import zipfile
from pathlib import Path

import numpy as np
import pytest

from master.fmu import build_fmus
from master.native import native_wanted
from tests import hosts

pytestmark = pytest.mark.fmu

#: the pantograph FMU's default preset (seed-350): 70 N static uplift, 50 kN/m contact spring
STATIC_FORCE = 70.0
CONTACT_STIFFNESS = 50000.0
STEP = 1e-3                       # the preset's time step: the FMU's own

needs_native = pytest.mark.skipif(not native_wanted(),
                                  reason="the hosts run the FMUs' own binary (no LD_PRELOAD), built on Linux x86_64")


@pytest.fixture(scope="module")
def pantograph(tmp_path_factory) -> Path:
    return build_fmus(tmp_path_factory.mktemp("fmus"))["PantocatPantograph"]


def _fmpy(fmu: Path, stop_time: float, inputs: np.ndarray | None = None) -> np.ndarray:
    from fmpy import simulate_fmu
    return simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=stop_time, output_interval=STEP,
                        input=inputs, output=["contact_force", "head_height"])


def _against_a_held_wire(force: np.ndarray, head: np.ndarray) -> None:
    """Pressed on a wire held at height 0 from a static start: the static force from the first
    step on, the head above the wire by the penetration of the contact spring."""
    assert np.allclose(force, force[0], rtol=1e-9, atol=0.0)
    assert abs(force[0] - STATIC_FORCE) < 0.01 * STATIC_FORCE
    assert np.allclose(head, force / CONTACT_STIFFNESS, rtol=1e-9, atol=0.0)


# ---- fmusim ------------------------------------------------------------------------------------

def test_fmusim_is_the_reference_fmus_one():
    import subprocess
    proc = subprocess.run([str(hosts.fmusim()), "--version"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.startswith("fmusim 0.0.39")


@needs_native
def test_fmusim_runs_the_pantograph_against_a_rigid_wire(pantograph, tmp_path):
    """The pantograph alone in fmusim (no Python in it, no LD_PRELOAD), its inputs unconnected: a
    wire held at height 0, then the same wire lifted by 5 cm at 0.2 s (an input file). The first
    run keeps the static force; in the second the head leaves the wire, catches it up and bounces
    on it; both equal fmpy's run of the same FMU."""
    held = hosts.run_fmusim(pantograph, stop_time=0.3, output_interval=STEP, out=tmp_path / "held.csv")
    assert held.dtype.names == ("time", "contact_force", "head_height")
    assert held.shape == (301,) and np.allclose(held["time"], np.arange(301) * STEP, rtol=0.0, atol=1e-12)
    _against_a_held_wire(held["contact_force"], held["head_height"])
    reference = _fmpy(pantograph, 0.3)
    assert np.array_equal(held["contact_force"], reference["contact_force"])

    lift = tmp_path / "lift.csv"                   # the wire's height and its one-step prediction
    lift.write_text("time,wire_height,predicted_height\n0,0,0\n0.2,0,0\n0.2,0.05,0.05\n0.6,0.05,0.05\n")
    lifted = hosts.run_fmusim(pantograph, stop_time=0.6, output_interval=STEP, input_file=lift,
                              out=tmp_path / "lifted.csv")
    t, force, head = lifted["time"], lifted["contact_force"], lifted["head_height"]
    _against_a_held_wire(force[t < 0.2], head[t < 0.2])
    assert np.all(force[(t > 0.2) & (t < 0.25)] == 0.0)                   # the wire left the head
    assert head[t > 0.25].max() > 0.05 and force[t > 0.3].max() > 2.0 * STATIC_FORCE   # caught up: impact
    assert 0.04 < head[-1] < 0.06
    inputs = np.array([(0.0, 0.0, 0.0), (0.2, 0.0, 0.0), (0.2, 0.05, 0.05), (0.6, 0.05, 0.05)],
                      dtype=[("time", "f8"), ("wire_height", "f8"), ("predicted_height", "f8")])
    reference = _fmpy(pantograph, 0.6, inputs)
    assert np.abs(force - reference["contact_force"]).max() < 1e-9 * force.max()


@needs_native
def test_fmusim_failures_raise_with_the_reason(pantograph, tmp_path):
    with pytest.raises(hosts.HostError, match="unknown preset"):
        hosts.run_fmusim(pantograph, stop_time=0.01, output_interval=STEP, start_values={"preset": "nope"},
                         out=tmp_path / "nope.csv")


# ---- OMSimulator -------------------------------------------------------------------------------

def test_omsimulator_runs_a_lua_script(tmp_path):
    import subprocess
    exe = hosts.omsimulator()
    proc = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.startswith("OMSimulator")
    script = tmp_path / "hello.lua"
    script.write_text('print("sum " .. (2 + 3))\nprint("version " .. oms_getVersion())\n'
                      'print("status " .. oms_status_ok .. " " .. oms_status_error)\n')
    proc = subprocess.run([str(exe), str(script)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert "sum 5" in lines and any(line.startswith("version OMSimulator") for line in lines)
    assert any(line.split()[:1] == ["status"] and float(line.split()[1]) == 0.0 for line in lines)
    script.write_text('error("no such thing")\n')
    proc = subprocess.run([str(exe), str(script)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode != 0 and "no such thing" in proc.stderr


@needs_native
def test_omsimulator_runs_the_pantograph_as_fmusim_does(pantograph, tmp_path):
    """The pantograph alone in OMSimulator's fixed-step master, its parameters of each type set
    after instantiation: fmusim's run, value for value; the result CSV keeps every digit."""
    out = tmp_path / "oms" / "pantograph.csv"
    table = hosts.run_omsimulator_fmu(pantograph, stop_time=0.3, step=STEP, out=out, set_after_instantiate={
        "preset": "seed-350", "index": 1, "use_start_wire_height": True, "start_wire_height": 0.0})
    force, head = table["model.root.fmu.contact_force"], table["model.root.fmu.head_height"]
    assert table.shape == (301,) and np.allclose(table["time"], np.arange(301) * STEP, rtol=0.0, atol=1e-12)
    _against_a_held_wire(force, head)
    in_fmusim = hosts.run_fmusim(pantograph, stop_time=0.3, output_interval=STEP, out=tmp_path / "fmusim.csv")
    assert np.array_equal(force, in_fmusim["contact_force"])
    written, names = hosts.read_csv(out), table.dtype.names or ()
    assert written.dtype.names == names and len(names) == 10
    assert all(np.array_equal(written[name], table[name]) for name in names)


@needs_native
def test_omsimulator_errors_raise_with_the_fmus_message(pantograph, tmp_path):
    with pytest.raises(hosts.HostError, match="unknown preset"):
        hosts.run_omsimulator_fmu(pantograph, stop_time=0.01, step=STEP, out=tmp_path / "bad.csv",
                                  set_after_instantiate={"preset": "no-such-preset"})


OMS_ANNOTATION = (
    '<ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations '
    'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd">'
    '<oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" stepSize="0.001" '
    'absoluteTolerance="1e-4" relativeTolerance="1e-4"/></oms:SimulationInformation></oms:Annotations>'
    '</ssc:Annotation></ssd:Annotations>')


def _pantograph_ssp(fmu: Path, path: Path, *, annotated: bool) -> Path:
    """An SSP 1.0 of the pantograph alone, with String, Real and Boolean parameter bindings: a
    static uplift of 90 N through the overrides."""
    ssd = f'''<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="alone">
  <ssd:System name="pantocat">
    <ssd:Elements>
      <ssd:Component name="pantograph" source="resources/PantocatPantograph.fmu"
          type="application/x-fmu-sharedlibrary">
        <ssd:Connectors>
          <ssd:Connector name="contact_force" kind="output"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="case"><ssv:Parameters>
            <ssv:Parameter name="preset"><ssv:String value="seed-350"/></ssv:Parameter>
            <ssv:Parameter name="overrides"><ssv:String value="pantograph.static_uplift = 90.0&#10;"/></ssv:Parameter>
            <ssv:Parameter name="use_start_wire_height"><ssv:Boolean value="true"/></ssv:Parameter>
            <ssv:Parameter name="start_wire_height"><ssv:Real value="0.0"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
    {OMS_ANNOTATION if annotated else ""}
  </ssd:System>
</ssd:SystemStructureDescription>
'''
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(fmu, "resources/PantocatPantograph.fmu")
    return path


@needs_native
def test_omsimulator_runs_an_ssp_with_its_string_bindings(pantograph, tmp_path):
    """OMSimulator drops String parameter bindings (an error logged for each): the runner sets
    them after instantiation, so the overrides' 90 N static uplift is what the pantograph presses
    with. An SSP without OMSimulator's annotation is refused with its messages."""
    ssp = _pantograph_ssp(pantograph, tmp_path / "alone.ssp", annotated=True)
    assert hosts.ssp_system(ssp) == ("pantocat", {"pantograph.preset": "seed-350",
                                                  "pantograph.overrides": "pantograph.static_uplift = 90.0\n"})
    table = hosts.run_omsimulator_ssp(ssp, stop_time=0.1, step=STEP, out=tmp_path / "alone.csv")
    force = table["alone.pantocat.pantograph.contact_force"]
    assert table.shape == (101,) and np.allclose(force, force[0], rtol=1e-9, atol=0.0)
    assert abs(force[0] - 90.0) < 0.9
    log = (tmp_path / "alone.log").read_text()                    # validated against the SSP schema
    assert "could not load the ssd schema" not in log and "does not conform" not in log
    with pytest.raises(hosts.HostError, match="Unable to add System"):
        hosts.run_omsimulator_ssp(_pantograph_ssp(pantograph, tmp_path / "plain.ssp", annotated=False),
                                  stop_time=0.1, step=STEP, out=tmp_path / "plain.csv")
