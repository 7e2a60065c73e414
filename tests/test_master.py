"""The master: orderings and iterations with in-process slaves, the CLI through a subprocess, and
the SSP export run by libcosim (an FMI importer this project did not write)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from master.cosim import CouplingOptions, Vehicle, cosimulate, direct_ports, fmu_parameters
from models.coupling.monolithic import MonolithicSolver
from models.params import ParameterError
from tests.helpers import short_line

ROOT = Path(__file__).resolve().parents[1]
CASE = {"simulation.speed_kmh": 300.0, "simulation.start_position": 60.0, "simulation.duration": 0.6,
        "pantograph.static_uplift": 200.0}


def _run(preset, **kw):
    cat, pan = direct_ports(preset)
    sim = preset.simulation
    options = CouplingOptions(exchange_period=kw.pop("h", sim.time_step), **kw)
    return cosimulate(cat, pan, Vehicle(sim.start_position, sim.speed), duration=preset.duration,
                      options=options).contact_force


def test_gauss_seidel_reproduces_the_monolithic_step():
    preset = short_line(**CASE)
    mono = MonolithicSolver(preset).run().contact_force
    assert np.abs(_run(preset) - mono).max() < 1e-8 * mono.max()


def test_iterated_jacobi_equals_gauss_seidel():
    preset = short_line(**CASE)
    gs = _run(preset)
    jacobi = _run(preset, coupling="jacobi")
    iterated = _run(preset, coupling="jacobi", iterations=1)
    assert np.abs(jacobi - gs).max() > 1e-3          # plain Jacobi lags by one exchange
    assert np.abs(iterated - gs).max() < 1e-9 * gs.max()


def test_explicit_coupling_is_worse_than_implicit_and_iterations_help_it():
    preset = short_line(**CASE)
    mono = MonolithicSolver(preset).run().contact_force
    explicit = np.abs(_run(preset, explicit=True) - mono).max()
    assert explicit > 100 * np.abs(_run(preset) - mono).max()
    iterated = np.abs(_run(preset, explicit=True, iterations=3) - mono).max()
    assert iterated < 0.5 * explicit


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
        res = cosimulate(FmuCatenary(c, cat_par), FmuPantograph(p, pan_par),
                         Vehicle(sim.start_position, sim.speed), duration=preset.duration,
                         options=CouplingOptions(exchange_period=sim.time_step, explicit=True, iterations=2))
    direct = _run(preset, explicit=True, iterations=2)
    assert np.abs(res.contact_force - direct).max() < 1e-9 * direct.max()


def test_bad_coupling_is_refused():
    preset = short_line(**CASE)
    with pytest.raises(ParameterError, match="coupling"):
        _run(preset, coupling="newton")


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "master", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


def test_cli_run_through_the_fmus(tmp_path):
    preset = short_line(**{**CASE, "simulation.duration": 1.0})
    path = tmp_path / "case.toml"
    path.write_text(preset.to_toml())
    out = tmp_path / "results"
    proc = _cli("run", "--preset", str(path), "--dropper", "beam", "--out", str(out),
                "--build-dir", str(tmp_path / "fmus"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "contact force" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["dropper_model"] == "beam"
    assert summary["inputs"]["solver"].startswith("co-simulation")
    assert set(summary["contact_force"]) == {"mean", "std", "stat_max", "stat_min", "max", "min", "loss_pct"}
    assert len(summary["droppers"]) == 4 * 9
    assert 100.0 < summary["contact_force"]["mean"] < 300.0
    data = np.load(out / "timeseries.npz")
    assert data["dropper_force"].shape == (data["time"].size, 36)
    mono = MonolithicSolver(preset.with_dropper_model("beam")).run()
    assert np.abs(data["contact_force"] - mono.contact_force).max() < 1e-6 * mono.contact_force.max()


@pytest.mark.parametrize("args, needle", [
    (["run", "--dropper", "chain"], "--dropper"),
    (["run", "--set", "catenary.contact_wire.tension=-1", "--monolithic"], "catenary.contact_wire.tension"),
    (["run", "--preset", "nowhere.toml"], "nowhere.toml"),
    (["run", "--exchange-period", "0.0013"], "exchange_period"),
    (["run", "--speed", "2000"], "simulation.duration"),
    (["run", "--monolithic", "--coupling", "jacobi"], "--monolithic"),
])
def test_cli_user_mistakes_give_one_line_and_status_2(tmp_path, args, needle):
    proc = _cli(*args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "results").exists()


def test_ssp_runs_in_libcosim_like_the_master(tmp_path):
    """The exported SSP, run by libcosim's fixed-step algorithm, gives the contact force of the
    master's Jacobi ordering at the same exchange period (both step every unit from t_n values)."""
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    from master.ssp import export_ssp
    preset = short_line(**CASE)
    toml = tmp_path / "case.toml"
    toml.write_text(preset.to_toml())
    ssp = export_ssp(str(toml), preset, tmp_path / "case.ssp", build_dir=tmp_path / "fmus")
    log_output_level(CosimLogLevel.WARNING)
    h = preset.simulation.time_step
    execution = CosimExecution.from_ssp_file(ssp_path=str(ssp), step_size=int(round(h * 1e9)))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    name = lambda s: s.decode() if isinstance(s, bytes) else s  # noqa: E731
    index = {name(s.name): s.index for s in execution.slave_infos()}
    ref = {name(v.name): v.reference for v in execution.slave_variables(index["pantograph"])}["contact_force"]
    n = int(round(preset.duration / h))
    forces = []
    for _ in range(n):
        execution.step()
        forces.append(observer.last_real_values(index["pantograph"], [ref])[0])
    master = _run(preset, coupling="jacobi", extrapolate=False)
    forces = np.array(forces)
    assert forces.std() > 1.0
    assert np.abs(forces - master[1:]).max() < 1e-6 * master.max()
