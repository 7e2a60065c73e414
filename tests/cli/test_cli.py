"""The command line through a subprocess: a run through the FMUs, and user mistakes in one line with status 2."""
import json
import subprocess
import sys

import numpy as np
import pytest

from models.coupling.monolithic import MonolithicSolver
from tests.helpers import CASE, ROOT, short_line


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "master", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


@pytest.mark.fmu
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
    assert set(summary["contact_force"]) == {"mean", "std", "stat_max", "stat_min", "max", "min", "loss_pct",
                                        "nq_proxy_pct"}
    assert len(summary["droppers"]) == 4 * 9
    assert 100.0 < summary["contact_force"]["mean"] < 300.0
    data = np.load(out / "timeseries.npz")
    assert data["dropper_force"].shape == (data["time"].size, 36)
    mono = MonolithicSolver(preset.with_dropper_model("beam")).run()
    assert np.abs(data["contact_force"] - mono.contact_force).max() < 1e-6 * mono.contact_force.max()


@pytest.mark.fmu
def test_cli_run_with_two_pantographs_through_the_fmus(tmp_path):
    """``--pantographs 2 --spacing S``: one column per pantograph printed, a ``pantographs`` block per
    pantograph in summary.json (the top-level blocks the leading one's), both in contact.csv, and
    the result of the monolithic solver."""
    preset = short_line(spans=6, **{**CASE, "simulation.duration": 1.5})
    path = tmp_path / "case.toml"
    path.write_text(preset.to_toml())
    out = tmp_path / "results"
    proc = _cli("run", "--preset", str(path), "--pantographs", "2", "--spacing", "25", "--out", str(out),
                "--build-dir", str(tmp_path / "fmus"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "leading" in proc.stdout and "#2" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["pantographs"] == 2 and summary["inputs"]["pantograph_offsets_m"] == [0.0, 25.0]
    lead, trail = summary["pantographs"]
    assert lead["contact_force"] == summary["contact_force"] and trail["offset_m"] == 25.0
    assert trail["analysis_section_m"] != lead["analysis_section_m"]           # each over its own section
    assert all(len(s["uplift_max_per_passage"]) == 2 for s in summary["supports"])
    header = (out / "contact.csv").read_text().splitlines()[0].split(",")
    assert "contact_force_2_N" in header and "position_2_m" in header
    data = np.load(out / "timeseries.npz")
    mono = MonolithicSolver(preset.replace(**{"train.pantographs": 2, "train.spacing": 25.0})).run()
    assert np.abs(data["contact_forces"] - mono.contact_forces).max() < 1e-6
    from master.analysis import contact_statistics
    again = contact_statistics(mono.time, mono.positions[:, 1], mono.contact_forces[:, 1],
                               tuple(trail["analysis_section_m"]))
    assert trail["contact_force"]["std"] == pytest.approx(again["std"], rel=1e-6)


@pytest.mark.parametrize("args, needle", [
    (["run", "--dropper", "chain"], "--dropper"),
    (["run", "--set", "catenary.contact_wire.tension=-1", "--monolithic"], "catenary.contact_wire.tension"),
    (["run", "--preset", "nowhere.toml"], "nowhere.toml"),
    (["run", "--exchange-period", "0.0013"], "exchange_period"),
    (["run", "--speed", "2000"], "simulation.speed_kmh"),
    (["run", "--speed", "420", "--duration", "8"], "simulation.duration"),
    (["run", "--monolithic", "--coupling", "jacobi"], "--monolithic"),
    (["run", "--monolithic", "--preset", "en50318-2002", "--set", "catenary.line.encumbrance=0.3"],
     "catenary.line.encumbrance"),
    (["run", "--exchange-period", "nan"], "exchange_period"),
    (["run", "--iterations", "-2"], "--iterations"),
    (["run", "--pantographs", "6"], "train.pantographs"),
    (["run", "--pantographs", "2", "--spacing", "0"], "train.spacing"),
    (["run", "--pantographs", "2", "--spacing", "700"], "train.spacing"),
    (["run", "--hold-force"], "--hold-force applies to --coupling jacobi"),
    (["export-container", "--out", "case.ssp"], "must end in .fmu"),
    (["build-fmus", "--speed", "-5"], "simulation.speed_kmh"),
])
def test_cli_user_mistakes_give_one_line_and_status_2(tmp_path, args, needle):
    proc = _cli(*args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "results").exists()




@pytest.mark.fmu
def test_cli_jacobi_with_the_force_held_and_case_fmus(tmp_path):
    """``run --coupling jacobi --hold-force`` gives the ordering of a fixed-step host (the master's
    Jacobi with the forces held); ``build-fmus`` with case options writes case FMUs whose
    DefaultExperiment is the case's."""
    from fmpy import read_model_description

    from tests.helpers import run_direct
    preset = short_line(**CASE)
    path = tmp_path / "case.toml"
    path.write_text(preset.to_toml())
    out = tmp_path / "held"
    proc = _cli("run", "--preset", str(path), "--coupling", "jacobi", "--hold-force", "--section", "60:100",
                "--out", str(out), "--build-dir", str(tmp_path / "fmus"), "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    force = np.load(out / "timeseries.npz")["contact_force"]
    held = run_direct(preset, coupling="jacobi", extrapolate=False)
    assert np.abs(force - held).max() < 1e-6 * held.max()
    assert np.abs(force - run_direct(preset, coupling="jacobi")).max() > 1e-3      # not the extrapolated one
    proc = _cli("build-fmus", "--preset", str(path), "--time-step", "0.001", "--out", str(tmp_path / "case"),
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    md = read_model_description(str(tmp_path / "case" / "PantocatCatenary.fmu"))
    assert float(md.defaultExperiment.stepSize) == 0.001
    assert float(md.defaultExperiment.stopTime) == pytest.approx(preset.duration)
