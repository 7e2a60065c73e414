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
    (["run", "--speed", "2000"], "simulation.speed_kmh"),
    (["run", "--speed", "420", "--duration", "8"], "simulation.duration"),
    (["run", "--monolithic", "--coupling", "jacobi"], "--monolithic"),
    (["run", "--monolithic", "--preset", "en50318-2002", "--set", "catenary.line.encumbrance=0.3"],
     "catenary.line.encumbrance"),
    (["run", "--exchange-period", "nan"], "exchange_period"),
    (["run", "--iterations", "-2"], "--iterations"),
])
def test_cli_user_mistakes_give_one_line_and_status_2(tmp_path, args, needle):
    proc = _cli(*args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "results").exists()


