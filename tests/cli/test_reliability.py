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


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmus")
    build = _cli("build-fmus", "--out", str(folder), cwd=folder)
    assert build.returncode == 0, build.stderr
    return folder


@pytest.mark.fmu
@pytest.mark.parametrize("signum, status, said", [(signal.SIGINT, 130, "interrupted"),
                                                  (signal.SIGTERM, 143, "terminated (SIGTERM)")])
@pytest.mark.parametrize("when", [0.0, 1.0], ids=["at-extraction", "mid-run"])
def test_ctrl_c_or_sigterm_during_an_fmu_run_exit_in_one_line_and_clean_up(tmp_path, built, signum, status, said,
                                                                         when):
    """SIGINT and SIGTERM, as the FMUs are extracted or in the middle of the run: one line, exit
    128 + the signal, no temporary folder and no partial results left."""
    path = tmp_path / "case.toml"
    path.write_text(short_line(spans=10, **{**SHORT, "simulation.duration": 5.0}).to_toml())
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "master", "run", "--preset", str(path), "--out",
                             str(tmp_path / "res"), "--build-dir", str(built)], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "TMPDIR": str(tmp)})
    deadline = time.monotonic() + 60
    while not any(p.name.startswith("pantocat-fmu-") for p in tmp.iterdir()):       # the FMUs are coming up
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.01)
    time.sleep(when)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert err.strip().splitlines() == [said], err
    assert list(tmp.iterdir()) == []
    assert not (tmp_path / "res").exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".res")]


@pytest.mark.parametrize("args, needle", [
    (["--set", "preset.name=../../escaped"], "preset.name"),
    (["--set", "preset.name=/tmp/abs"], "preset.name"),
    (["--set", "preset.name=.hidden"], "preset.name"),
    (["--set", "preset.name=" + "x" * 300], "preset.name"),
    (["--set", "catenary.line.n_spans=1" + "0" * 400], "401 digits"),
    (["--set", "catenary.contact_wire.tension=1" + "0" * 400], "401 digits"),
    (["--set", "catenary.contact_wire.tension=20000\nsimulation.speed_kmh = 100"], "one value only"),
    (["--set", "preset.name=abc\ndef"], "one value only"),
    (["--out", "x" * 300], "at most 255"),
    (["--out", "abc/" * 1100], "at most 4095"),
])
def test_names_and_values_that_would_escape_or_overflow_are_refused(tmp_path, args, needle):
    """A preset's name that would put the results elsewhere, numbers beyond any float, TOML lines
    after a value, and output names longer than the system allows: one line, status 2, nothing
    written (in the folder or above it)."""
    args = [a.replace("\\n", "\n") for a in args]
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    proc = _cli("run", "--monolithic", "--preset", str(_case(tmp_path)), *args, cwd=work)
    _one_line_error(proc, needle)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["a", "b", "case.toml"]


def test_a_write_that_fails_leaves_nothing_and_says_what_in_one_line(tmp_path):
    """A file-size limit (as a full disk) while the results are written: exit 1, one line naming the
    results folder, no partial folder."""
    import resource

    def limit():                                   # in the child: 256 kB files at most
        resource.setrlimit(resource.RLIMIT_FSIZE, (256 * 1024, 256 * 1024))

    proc = _cli("run", "--monolithic", "--preset", str(_case(tmp_path)), "--out", str(tmp_path / "res"), "--quiet",
                cwd=tmp_path, preexec_fn=limit)
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(tmp_path / "res") in lines[0] and "File too large" in lines[0], proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]


def test_the_free_space_a_run_needs_is_checked_before_it_starts(tmp_path, monkeypatch):
    import shutil
    from collections import namedtuple

    from master.files import OutputError
    from master.run import check_space
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10**9, 10**9 - 1000, 1000))
    with pytest.raises(OutputError) as err:
        check_space(short_line(**SHORT), tmp_path / "res", fmus=False)
    assert "free some space" in str(err.value) and "has 1.0 kB free" in str(err.value)
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage(10**12, 0, 10**12))
    check_space(short_line(**SHORT), tmp_path / "res", fmus=True)


def test_a_truncated_record_is_a_one_line_error_for_report_and_compare(tmp_path):
    from master.run import SolverOptions, run_case
    run_case(short_line(**SHORT), options=SolverOptions(monolithic=True), out=tmp_path / "res")
    npz = tmp_path / "res" / "timeseries.npz"
    npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 3])
    for args in (["report", str(tmp_path / "res")], ["compare", str(tmp_path / "res"), str(tmp_path / "res"),
                                                        "--out", str(tmp_path / "cmp")]):
        _one_line_error(_cli(*args, cwd=tmp_path), "cannot be read")


@pytest.mark.fmu
@pytest.mark.parametrize("damage, needle", [
    ("truncated", "cannot be read as an FMU"),
    ("binary", "its binary cannot be loaded"),
    ("resources", "fmi2Instantiate failed: [3] no FMU resources"),
])
def test_a_broken_fmu_in_the_build_folder_is_one_line_with_its_reason(tmp_path, built, damage, needle):
    """An FMU broken after its build: exit 1, one line with the FMU's own reason, no temporary
    folder left."""
    import shutil
    import zipfile
    build = tmp_path / "fmus"
    shutil.copytree(built, build)
    fmu = build / "PantocatCatenary.fmu"
    with zipfile.ZipFile(fmu) as z:
        items = {i.filename: z.read(i.filename) for i in z.infolist()}
    if damage == "truncated":
        fmu.write_bytes(fmu.read_bytes()[:1000])
    else:
        if damage == "binary":
            items["binaries/linux64/PantocatCatenary.so"] = b"not a library"
        else:
            items = {k: v for k, v in items.items() if not k.startswith("resources/")}
        with zipfile.ZipFile(fmu, "w") as z:
            for name, data in items.items():
                z.writestr(name, data)
    for p in build.iterdir():                         # newer than every source: not rebuilt
        os.utime(p)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = _cli("run", "--preset", str(_case(tmp_path)), "--build-dir", str(build), "--out", str(tmp_path / "res"),
                cwd=tmp_path, env={"TMPDIR": str(tmp)})
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert list(tmp.iterdir()) == [] and not (tmp_path / "res").exists()


def test_negative_option_values_are_judged_like_any_other(tmp_path):
    case = _case(tmp_path)
    _one_line_error(_cli("run", "--monolithic", "--preset", str(case), "--section", "-100:50", cwd=tmp_path),
                    "must lie on the line")
    _one_line_error(_cli("run", "--monolithic", "--preset", str(case), "--time-step", "-5e-4", cwd=tmp_path),
                    "simulation.time_step")
    _one_line_error(_cli("run", "--monolithic", "--preset", str(case), "--speed", "-300", cwd=tmp_path),
                    "simulation.speed_kmh")
    assert os.listdir(tmp_path) == ["case.toml"]


def test_another_case_never_replaces_a_default_results_folder(tmp_path):
    """The default folder names the preset, dropper and speed; a case that differs in more (a time
    step, a --set) gets its own folder, the same case the same one."""
    case = _case(tmp_path)
    runs = [[], ["--time-step", "0.00025"], ["--set", "catenary.contact_wire.tension=21000"], []]
    for extra in runs:
        proc = _cli("run", "--monolithic", "--preset", str(case), "--quiet", "--section", "60:100", *extra,
                    cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in (tmp_path / "results").iterdir() if not p.name.startswith("."))
    assert len(names) == 3 and names[0] == "en50318-2002-rod-300", names
    assert all(n.startswith("en50318-2002-rod-300-") and len(n) == len("en50318-2002-rod-300-") + 8 for n in names[1:])
