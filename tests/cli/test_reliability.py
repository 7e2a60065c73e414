"""Nothing a user wrote is lost, a second writer is refused, a killed or interrupted run leaves
nothing behind, and a valid run never fails at the line's end."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from master.files import output_lock
from tests.helpers import ROOT, short_line

#: a short monolithic case that the CLI runs in about a second
SHORT = {"simulation.speed_kmh": 300.0, "simulation.start_position": 60.0, "simulation.duration": 1.0}


def _cli(*args, cwd, env=None, **kw):
    base = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "master", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600, env={**base, **(env or {})}, **kw)


def _case(tmp_path: Path) -> Path:
    path = tmp_path / "case.toml"
    path.write_text(short_line(**SHORT).to_toml())
    return path


def _one_line_error(proc, needle):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr, proc.stderr


def test_a_users_file_or_folder_is_never_replaced(tmp_path):
    case = _case(tmp_path)
    afile = tmp_path / "afile"
    afile.write_text("mine")
    mydata = tmp_path / "mydata"
    mydata.mkdir()
    (mydata / "notes.txt").write_text("mine too")
    for out in (afile, mydata, afile / "sub"):
        _one_line_error(_cli("run", "--monolithic", "--preset", str(case), "--out", str(out), cwd=tmp_path), str(out))
    assert afile.read_text() == "mine" and (mydata / "notes.txt").read_text() == "mine too"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "case.toml", "mydata"]   # nothing else made
    _one_line_error(_cli("run", "--monolithic", "--preset", str(case), "--out", ".", cwd=mydata), "current")
    _one_line_error(_cli("export-ssp", "--preset", str(case), "--out", str(mydata), cwd=tmp_path), str(mydata))
    _one_line_error(_cli("export-ssp", "--preset", str(case), "--out", str(afile), cwd=tmp_path), "not an SSP")
    _one_line_error(_cli("validate", "en50318", "--out", str(mydata), cwd=tmp_path), "other files")
    _one_line_error(_cli("build-fmus", "--out", str(afile), cwd=tmp_path), "not a folder")
    assert afile.read_text() == "mine" and sorted(p.name for p in mydata.iterdir()) == ["notes.txt"]


def test_a_results_folder_is_replaced_and_a_second_writer_refused(tmp_path):
    case = _case(tmp_path)
    out = tmp_path / "res"
    first = _cli("run", "--monolithic", "--preset", str(case), "--out", str(out), "--quiet", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    stamp = json.loads((out / "summary.json").read_text())["timing"]["wall_s"]
    again = _cli("run", "--monolithic", "--preset", str(case), "--out", str(out), "--quiet", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert json.loads((out / "summary.json").read_text())["timing"]["wall_s"] != stamp     # a new result
    with output_lock(out):                                                            # another run is writing
        proc = _cli("run", "--monolithic", "--preset", str(case), "--out", str(out), cwd=tmp_path)
        _one_line_error(proc, "being written by another run")
    assert (out / "summary.json").is_file()


def test_a_killed_writers_partial_folders_are_cleaned_on_the_next_run(tmp_path):
    case = _case(tmp_path)
    out = tmp_path / "res"
    partial = tmp_path / ".res.x1y2z3"                  # what a writer killed mid-write leaves
    partial.mkdir()
    (partial / "summary.json").write_text("{")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    dead = tmp / "pantocat-fmu-999999999-abc"            # a temporary FMU copy of a process that is gone
    dead.mkdir()
    proc = _cli("run", "--preset", str(case), "--out", str(out), "--build-dir", str(tmp_path / "fmus"), "--quiet",
                cwd=tmp_path, env={"TMPDIR": str(tmp)})
    assert proc.returncode == 0, proc.stderr
    assert not partial.exists() and not dead.exists()
    assert sorted(p.name for p in tmp.iterdir()) == []                 # the run's own temporary folders too
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


@pytest.mark.fmu
def test_ctrl_c_during_an_fmu_run_exits_130_in_one_line_and_cleans_up(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(short_line(spans=10, **{**SHORT, "simulation.duration": 5.0}).to_toml())
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    build = _cli("build-fmus", "--out", str(tmp_path / "fmus"), cwd=tmp_path)
    assert build.returncode == 0, build.stderr
    proc = subprocess.Popen([sys.executable, "-m", "master", "run", "--preset", str(path), "--out",
                             str(tmp_path / "res"), "--build-dir", str(tmp_path / "fmus")], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "TMPDIR": str(tmp)})
    deadline = time.monotonic() + 60
    while not any(p.name.startswith("pantocat-fmu-") for p in tmp.iterdir()):       # the FMUs are up
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["interrupted"], err
    assert list(tmp.iterdir()) == []
    assert not (tmp_path / "res").exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".res")]


def test_negative_option_values_are_judged_like_any_other(tmp_path):
    case = _case(tmp_path)
    _one_line_error(_cli("run", "--monolithic", "--preset", str(case), "--section", "-100:50", cwd=tmp_path),
                    "must lie on the line")
    _one_line_error(_cli("run", "--monolithic", "--preset", str(case), "--time-step", "-5e-4", cwd=tmp_path),
                    "simulation.time_step")
    _one_line_error(_cli("run", "--monolithic", "--preset", str(case), "--speed", "-300", cwd=tmp_path),
                    "simulation.speed_kmh")
    assert os.listdir(tmp_path) == ["case.toml"]
