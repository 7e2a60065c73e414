"""The master: orderings and iterations with in-process slaves, the CLI through a subprocess, and
the SSP export run by libcosim (an FMI importer this project did not write)."""

import numpy as np
import pytest

from master.cosim import CouplingOptions, Vehicle, cosimulate, fmu_parameters
from tests.helpers import CASE, run_direct, run_direct_all, short_line
from tests.hosts import run_ecos_ssp

pytestmark = pytest.mark.fmu


def test_iterations_through_fmus_free_their_states(tmp_path):
    """Rollback every exchange through fmpy: runs, and equals the direct ports' result."""
    from master.cosim import FmuCatenary, FmuPantograph
    from master.fmu import FmuInstance, build_fmus
    preset = short_line(**{**CASE, "simulation.duration": 0.1})
    path = tmp_path / "case.toml"
    path.write_text(preset.to_toml())
    fmus = build_fmus(tmp_path / "fmus")
    sim = preset.simulation
    with FmuInstance(fmus["PantocatCatenary"], "c") as c, FmuInstance(fmus["PantocatPantograph"], "p") as p:
        cat_par, pan_par = fmu_parameters(preset, str(path))
        res = cosimulate(FmuCatenary(c, cat_par), [FmuPantograph(p, pan_par[0])],
                         Vehicle(sim.start_position, sim.speed), duration=preset.duration,
                         options=CouplingOptions(exchange_period=sim.time_step, explicit=True, iterations=2))
    direct = run_direct(preset, explicit=True, iterations=2)
    assert np.abs(res.contact_force - direct).max() < 1e-9 * direct.max()


def _contact_force_in_libcosim(ssp, preset, instances=("pantograph",)) -> np.ndarray:
    """The pantographs' contact forces (steps × instances; one column when one) after each step of
    libcosim's fixed-step run of ``ssp``."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.WARNING)
    h = preset.simulation.time_step
    execution = CosimExecution.from_ssp_file(ssp_path=str(ssp), step_size=int(round(h * 1e9)))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    name = lambda s: s.decode() if isinstance(s, bytes) else s  # noqa: E731
    index = {name(s.name): s.index for s in execution.slave_infos()}
    refs = [{name(v.name): v.reference for v in execution.slave_variables(index[inst])}["contact_force"]
            for inst in instances]
    forces = []
    for _ in range(int(round(preset.duration / h))):
        execution.step()
        forces.append([observer.last_real_values(index[inst], [ref])[0] for inst, ref in zip(instances, refs)])
    out = np.array(forces)
    return out[:, 0] if len(instances) == 1 else out


def test_a_two_pantograph_ssp_with_roof_motion_runs_in_libcosim_like_the_master(tmp_path):
    """Two pantograph instances on the catenary's ports 1 and 2, the vehicle FMU giving both
    positions and a recorded roof motion (carried inside the SSP): libcosim's run equals the
    master's Jacobi ordering with the forces held."""
    pytest.importorskip("libcosimpy")
    import math
    import shutil

    from master.ssp import export_case
    t = np.arange(0.0, 1.0, 5e-4).tolist()
    text = "time_s,displacement_m\n" + "".join(f"{a!r},{0.005 * math.sin(2 * math.pi * 4.0 * a)!r}\n" for a in t)
    roof = tmp_path / "roof.csv"
    roof.write_text(text)
    preset = short_line(**{**CASE, "train.pantographs": 2, "train.spacing": 30.0, "train.roof_motion": str(roof)})
    written, _ = export_case(preset, "en50318-2002", tmp_path / "made" / "case.ssp", build_dir=tmp_path / "fmus")
    ssp = tmp_path / "moved" / "case.ssp"
    ssp.parent.mkdir()
    shutil.move(written, ssp)
    roof.unlink()                                  # the roof motion travels inside the SSP
    forces = _contact_force_in_libcosim(ssp, preset, ("pantograph", "pantograph_2"))
    roof.write_text(text)
    master = run_direct_all(preset, coupling="jacobi", extrapolate=False)
    assert forces.shape == (master.shape[0] - 1, 2) and forces.std(axis=0).min() > 1.0
    assert np.abs(forces - master[1:]).max() < 1e-6 * master.max()


def test_ssp_runs_in_libcosim_like_the_master(tmp_path):
    """The exported SSP, moved to another folder and run by libcosim's fixed-step algorithm, gives
    the contact force of the master's Jacobi ordering with the force held (both step every unit
    from t_n values)."""
    pytest.importorskip("libcosimpy")
    import shutil
    import zipfile

    from master.ssp import export_case
    preset = short_line(**CASE)
    written, ref = export_case(preset, "en50318-2002", tmp_path / "made" / "case.ssp", build_dir=tmp_path / "fmus")
    assert ref == "en50318-2002"                                   # the preset travels inside the SSP
    assert not list((tmp_path / "made").glob("*.toml"))
    ssd = zipfile.ZipFile(written).read("SystemStructure.ssd").decode()
    assert str(tmp_path) not in ssd and "catenary.line.n_spans = 4" in ssd.replace("&#10;", "\n")
    ssp = tmp_path / "moved" / "case.ssp"                          # the SSP works where it is moved to
    ssp.parent.mkdir()
    shutil.move(written, ssp)
    shutil.rmtree(tmp_path / "made")
    forces = _contact_force_in_libcosim(ssp, preset)
    master = run_direct(preset, coupling="jacobi", extrapolate=False)
    assert forces.std() > 1.0
    assert np.abs(forces - master[1:]).max() < 1e-6 * master.max()


def test_ssp_runs_in_ecos_like_the_master(tmp_path):
    """ecos (another independent importer) applies one named parameter set to the whole system:
    every component's parameters are in the set "case", and the run gives the master's Jacobi
    ordering with the force held."""
    from master.ssp import PARAMETER_SET, export_case
    preset = short_line(**CASE)
    written, _ = export_case(preset, "en50318-2002", tmp_path / "case.ssp", build_dir=tmp_path / "fmus")
    forces = run_ecos_ssp(written, stop_time=preset.duration, step=preset.simulation.time_step,
                          parameter_set=PARAMETER_SET)[1:]
    master = run_direct(preset, coupling="jacobi", extrapolate=False)
    assert forces.std() > 1.0
    assert np.abs(forces - master[1:]).max() < 1e-6 * master.max()


def test_ssp_carries_a_preset_that_no_overrides_express(tmp_path):
    """A case that unsets a value the shipped preset sets travels inside the SSP as the preset's
    TOML text: nothing is written beside the SSP, and the moved SSP runs in libcosim like the master."""
    pytest.importorskip("libcosimpy")
    import shutil
    import zipfile
    from xml.etree import ElementTree

    from master.ssp import export_case
    from models.presets import load_preset
    preset = short_line(**CASE).replace(**{"catenary.droppers.axial_stiffness": None})
    assert preset.overrides_from(load_preset("en50318-2002")) is None
    written, how = export_case(preset, "en50318-2002", tmp_path / "made" / "case.ssp", build_dir=tmp_path / "fmus")
    assert how == "as TOML text" and sorted(p.name for p in (tmp_path / "made").iterdir()) == ["case.ssp"]
    ssd = ElementTree.fromstring(zipfile.ZipFile(written).read("SystemStructure.ssd"))
    carried = [p for p in ssd.iter("{http://ssp-standard.org/SSP1/SystemStructureParameterValues}Parameter")
               if p.get("name") == "preset"]
    assert len(carried) == 2 and all(load_preset(next(iter(p)).get("value")) == preset for p in carried)
    ssp = tmp_path / "moved" / "case.ssp"
    ssp.parent.mkdir()
    shutil.move(written, ssp)
    shutil.rmtree(tmp_path / "made")
    forces = _contact_force_in_libcosim(ssp, preset)
    master = run_direct(preset, coupling="jacobi", extrapolate=False)
    assert np.abs(forces - master[1:]).max() < 1e-6 * master.max()
