"""Third-party FMI hosts for the tests: fmusim and OMSimulator, found or made ready, and run.

- **fmusim** (Modelica Reference-FMUs v0.0.39, the last release with it) is built by
  ``.ci/build-fmusim`` from ``../shared/vendor/Reference-FMUs-0.0.39-src.tar.gz`` into
  ``$XDG_CACHE_HOME/pantocat/hosts/fmusim-0.0.39/fmusim`` (``~/.cache`` without XDG_CACHE_HOME);
  :func:`fmusim` takes ``$FMUSIM``, then that build (while it is of the tarball there), then
  ``fmusim`` on PATH.
- **OMSimulator 3.0** is unpacked from ``../shared/vendor/omsimulator-3.0.0-linux64.tar.gz`` into
  ``…/pantocat/hosts/omsimulator-3.0.0`` on first use; ``$OMSIMULATOR`` names another executable.

Both cache folders hold ``source.sha256``, the archive they were made from. A host that cannot be
had fails the test in CI (``CI`` set and not false) and skips it elsewhere: see :func:`require`.
The FMUs run with no ``LD_PRELOAD``, ``PYTHONPATH`` or ``PYTHONHOME`` (the FMUs' own binary finds
its Python itself), unless ``env`` says otherwise.

``python -m tests.hosts`` makes both hosts ready and prints where they are (``.ci/run`` does it
before the tests); it exits 1, with the reasons, when one cannot be had.
"""
from __future__ import annotations

import csv
import hashlib
import math
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import NoReturn
from xml.etree import ElementTree

import numpy as np
import pytest

__all__ = ["FMUSIM_SOURCE", "OMSIMULATOR_ARCHIVE", "HostError", "cache_dir", "fmusim", "in_ci", "omsimulator",
           "read_csv", "require", "run_ecos_ssp", "run_fmusim", "run_omsimulator_fmu", "run_omsimulator_ssp"]

ROOT = Path(__file__).resolve().parents[1]
VENDOR = ROOT.parent / "shared" / "vendor"
FMUSIM_SOURCE = VENDOR / "Reference-FMUs-0.0.39-src.tar.gz"
FMUSIM_FOLDER = "fmusim-0.0.39"
OMSIMULATOR_ARCHIVE = VENDOR / "omsimulator-3.0.0-linux64.tar.gz"
OMSIMULATOR_FOLDER = "omsimulator-3.0.0"
STAMP = "source.sha256"
#: seconds a host run may take before it is stopped
TIMEOUT = 600.0
#: the variables a host with no Python in it runs without (a Python host's would mislead the FMUs)
PYTHON_VARIABLES = ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")

Value = str | float | int | bool


class HostError(RuntimeError):
    """A host run failed: its exit code and what it printed are in the message."""


def in_ci() -> bool:
    """Whether this is a CI run (``CI`` set to anything but empty, 0, false or no)."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def require(reason: str) -> NoReturn:
    """Something the test needs is missing: fail with ``reason`` in CI, skip elsewhere."""
    if in_ci():
        pytest.fail(f"{reason} (CI must provide it: .ci/run)", pytrace=False)
    pytest.skip(reason)


def cache_dir() -> Path:
    """Where the hosts are built or unpacked: ``$XDG_CACHE_HOME/pantocat/hosts``."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "pantocat" / "hosts"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _stamp_matches(folder: Path, archive: Path) -> bool:
    """Whether ``folder`` was made from ``archive`` (or the archive is not here to tell)."""
    stamp = folder / STAMP
    if not archive.is_file():
        return True
    return stamp.is_file() and stamp.read_text().strip() == _sha256(archive)


def _executable(path: Path) -> bool:
    return path.is_file() and os.access(path, os.X_OK)


def locate_fmusim() -> Path | str:
    """fmusim's path, or why it cannot be had."""
    named = os.environ.get("FMUSIM")
    if named:
        return Path(named) if _executable(Path(named)) else f"FMUSIM={named} is not an executable file"
    built = cache_dir() / FMUSIM_FOLDER / "fmusim"
    if _executable(built) and _stamp_matches(built.parent, FMUSIM_SOURCE):
        return built
    on_path = shutil.which("fmusim")
    if on_path:
        return Path(on_path)
    stale = " (the one there is of another source: run it again)" if _executable(built) else ""
    return f"fmusim is not built here: .ci/build-fmusim builds it into {built}{stale}; FMUSIM=path selects another"


def fmusim() -> Path:
    """The fmusim executable; fails the test in CI, skips it elsewhere, when there is none."""
    found = locate_fmusim()
    if isinstance(found, str):
        require(found)
    return found


def _unpack(archive: Path, folder: Path) -> None:
    """Unpack ``archive`` (one top folder) as ``folder``, stamped, replacing a stale one."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{folder.name}-", dir=folder.parent))
    try:
        with tarfile.open(archive) as tar:
            members = tar.getmembers()
            for member in members:
                target = (work / member.name).resolve()
                if not target.is_relative_to(work.resolve()) or member.islnk() or member.isdev():
                    raise HostError(f"{archive}: refusing to unpack {member.name!r}")
            if hasattr(tarfile, "data_filter"):
                tar.extractall(work, filter="data")
            else:                                           # Python 3.11 before 3.11.4: checked above
                tar.extractall(work)
        tops = list(work.iterdir())
        if len(tops) != 1 or not tops[0].is_dir():
            raise HostError(f"{archive}: expected one top folder, found {sorted(p.name for p in tops)}")
        (tops[0] / STAMP).write_text(_sha256(archive) + "\n")
        if folder.exists():
            shutil.rmtree(folder)
        try:
            tops[0].rename(folder)
        except OSError:
            if not (folder / STAMP).is_file():             # another process unpacked it meanwhile
                raise
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _schema_beside(exe: Path) -> None:
    """OMSimulator 3.0 looks for the SSP and FMI schemas in ``bin/schema``; the archive has them in
    ``lib/x86_64-linux-gnu/OMSimulator/schema``: link them there, so it validates what it imports."""
    schema = exe.parent / "schema"
    shipped = exe.parent.parent / "lib" / "x86_64-linux-gnu" / "OMSimulator" / "schema"
    if not schema.exists() and shipped.is_dir():
        try:
            schema.symlink_to(os.path.relpath(shipped, schema.parent), target_is_directory=True)
        except FileExistsError:
            pass


def locate_omsimulator() -> Path | str:
    """OMSimulator's path (unpacking it on first use), or why it cannot be had."""
    named = os.environ.get("OMSIMULATOR")
    if named:
        return Path(named) if _executable(Path(named)) else f"OMSIMULATOR={named} is not an executable file"
    folder = cache_dir() / OMSIMULATOR_FOLDER
    exe = folder / "bin" / "OMSimulator"
    if _executable(exe) and _stamp_matches(folder, OMSIMULATOR_ARCHIVE):
        _schema_beside(exe)
        return exe
    if OMSIMULATOR_ARCHIVE.is_file():
        try:
            _unpack(OMSIMULATOR_ARCHIVE, folder)
        except (OSError, tarfile.TarError, HostError) as err:
            return f"OMSimulator could not be unpacked from {OMSIMULATOR_ARCHIVE} into {folder}: {err}"
        if _executable(exe):
            _schema_beside(exe)
            return exe
        return f"{OMSIMULATOR_ARCHIVE} has no bin/OMSimulator"
    on_path = shutil.which("OMSimulator")
    if on_path:
        return Path(on_path)
    return f"OMSimulator is not here: no {OMSIMULATOR_ARCHIVE} to unpack, none on PATH; OMSIMULATOR=path selects one"


def omsimulator() -> Path:
    """The OMSimulator executable; fails the test in CI, skips it elsewhere, when there is none."""
    found = locate_omsimulator()
    if isinstance(found, str):
        require(found)
    return found


def _host_env(env: Mapping[str, str] | None) -> dict[str, str]:
    if env is not None:
        return dict(env)
    return {k: v for k, v in os.environ.items() if k not in PYTHON_VARIABLES}


def _run(cmd: list[str], *, what: str, timeout: float, env: Mapping[str, str] | None,
         cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, errors="replace", timeout=timeout,
                              env=_host_env(env), cwd=cwd, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as err:
        out = err.stdout.decode("utf-8", "replace") if isinstance(err.stdout, bytes) else (err.stdout or "")
        raise HostError(f"{what} did not finish within {timeout:g} s: {' '.join(cmd)}\n{out[-3000:]}") from err
    if proc.returncode != 0:
        raise HostError(f"{what} exited with {proc.returncode}: {' '.join(cmd)}\n"
                        f"stderr:\n{proc.stderr[-4000:]}\nstdout:\n{proc.stdout[-4000:]}")
    return proc


# ---- result files ------------------------------------------------------------------------------

def read_csv(path: Path) -> np.ndarray:
    """A CSV file with a header row as a structured array: a float column where every value is a
    number, a string column otherwise (quotes removed)."""
    with open(path, newline="") as f:
        rows = [[cell.strip() for cell in row] for row in csv.reader(f, skipinitialspace=True) if row]
    if not rows:
        raise HostError(f"{path}: empty")
    header, body = rows[0], rows[1:]
    if any(len(row) != len(header) for row in body):
        raise HostError(f"{path}: rows of another length than the header ({len(header)} columns)")
    columns: list[list[float] | list[str]] = []
    dtype: list[tuple[str, str]] = []
    for j, name in enumerate(header):
        cells = [row[j] for row in body]
        try:
            columns.append([float(c) for c in cells])
            dtype.append((name, "f8"))
        except ValueError:
            columns.append(cells)
            dtype.append((name, f"U{max([len(c) for c in cells] + [1])}"))
    out = np.empty(len(body), dtype=dtype)
    for (name, _), values in zip(dtype, columns):
        out[name] = values
    return out


def write_csv(table: np.ndarray, path: Path) -> None:
    """A structured array of floats as CSV, every value as Python's shortest round-trip repr."""
    names = list(table.dtype.names or ())
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(names)
        for row in table:
            writer.writerow([repr(float(row[name])) for name in names])


def read_omsimulator_mat(path: Path) -> np.ndarray:
    """An OMSimulator result file (``.mat``, MAT v4 "binTrans", every value a double) as a
    structured array: ``time`` and every recorded signal, one row per communication point (the
    last record of each time: OMSimulator records a point before and after the step's events).
    Parameters (constant over the run) are left out."""
    from scipy.io import loadmat
    m = loadmat(str(path), chars_as_strings=False)
    def column_text(matrix: np.ndarray, j: int) -> str:
        return "".join(matrix[:, j]).rstrip("\x00").strip()
    names = [column_text(m["name"], j) for j in range(m["name"].shape[1])]
    info, data = m["dataInfo"], m["data_2"]
    keep = [(n, int(info[1, j])) for j, n in enumerate(names) if j == 0 or int(info[0, j]) == 2]
    time = data[0]
    last = np.append(np.diff(time) != 0.0, True)     # the last record of each time
    out = np.empty(int(last.sum()), dtype=[(n, "f8") for n, _ in keep])
    for name, k in keep:                               # k: 1-based row of data_2, negative when negated
        out[name] = math.copysign(1.0, k) * data[abs(k) - 1][last]
    return out


# ---- fmusim ------------------------------------------------------------------------------------

def run_fmusim(fmu: Path, *, stop_time: float, output_interval: float, start_values: dict[str, str] | None = None,
               input_file: Path | None = None, out: Path, timeout: float = TIMEOUT,
               env: Mapping[str, str] | None = None) -> np.ndarray:
    """Run ``fmu`` as co-simulation in fmusim from 0 to ``stop_time``, a step and an output every
    ``output_interval`` (a multiple of the FMU's own step), and return its output CSV (written to
    ``out``) as a structured array. ``start_values`` are fmusim's ``--start-value`` (set before
    initialization), ``input_file`` its ``--input-file`` (a CSV with a ``time`` column). Raises
    :class:`HostError` with fmusim's output on a non-zero exit or after ``timeout`` seconds."""
    cmd = [str(fmusim()), "--interface-type", "cs", "--stop-time", repr(float(stop_time)),
           "--output-interval", repr(float(output_interval)), "--output-file", str(out)]
    for name, value in (start_values or {}).items():
        cmd += ["--start-value", name, value]
    if input_file is not None:
        cmd += ["--input-file", str(input_file)]
    cmd.append(str(fmu))
    _run(cmd, what="fmusim", timeout=timeout, env=env)
    return read_csv(out)


# ---- OMSimulator -------------------------------------------------------------------------------

def lua_string(text: str) -> str:
    """``text`` as a Lua string literal (printable ASCII as is, every other byte escaped)."""
    parts = []
    for byte in text.encode("utf-8"):
        char = chr(byte)
        parts.append(char if 32 <= byte < 127 and char not in '"\\' else f"\\{byte:03d}")
    return '"' + "".join(parts) + '"'


def _lua_setter(name: str, value: Value) -> str:
    """The checked Lua call that sets ``name`` (``COMPONENT.VAR`` under the Lua ``system``)."""
    if isinstance(value, bool):
        setter, text = "oms_setBoolean", "true" if value else "false"
    elif isinstance(value, int):
        setter, text = "oms_setInteger", str(value)
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{name}: OMSimulator cannot be given {value}")
        setter, text = "oms_setReal", repr(value)
    elif isinstance(value, str):
        setter, text = "oms_setString", lua_string(value)
    else:
        raise TypeError(f"{name}: a value of type {type(value).__name__}")
    return f"check({setter}(system .. {lua_string('.' + name)}, {text}), {lua_string(f'{setter} {name}')})"


LUA_PRELUDE = '''\
local function check(status, what)
  if status ~= oms_status_ok and status ~= oms_status_warning then
    error(what .. " returned status " .. tostring(status))
  end
end
'''

#: printed by the script's last line: the script ran to its end
LUA_DONE = "pantocat: the script ran to its end"

#: what OMSimulator 3.0 logs for each String parameter binding of an SSP, which it does not apply
STRING_BINDING_ERROR = "Failed to import ssv:Parameter:Unknown ParameterBinding-type"
#: the warnings that fail a run all the same: an SSD that its schema validation rejects
FAILING_WARNINGS = ("does not conform to the SSP standard schema",)


def _run_lua(setup: str, model: str, system: str, *, stop_time: float, step: float, out: Path,
             values: Mapping[str, Value], expected_errors: Mapping[str, int], timeout: float,
             env: Mapping[str, str] | None) -> np.ndarray:
    """Run the Lua ``setup`` (which defines the Lua variable ``model`` and the system ``system``
    in it), then a fixed-step run of it to ``stop_time``; ``values`` (``COMPONENT.VAR`` under the
    system) are set after instantiation. Results: ``out`` (CSV, full precision) and the structured
    array returned; beside it, ``out`` with the suffix ``.mat`` (OMSimulator's own result file, full
    precision: its CSV writer keeps 12 digits and has no setting for more), ``.lua`` (the script)
    and ``.log`` (what OMSimulator printed)."""
    exe = omsimulator()
    if step <= 0.0 or stop_time <= 0.0:
        raise ValueError(f"stop_time {stop_time} and step {step} must be positive")
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    mat, script = out.with_suffix(".mat"), out.with_suffix(".lua")
    mat.unlink(missing_ok=True)
    lines = [LUA_PRELUDE, setup,
             f"local system = {model} .. {lua_string('.' + system)}",
             f"check(oms_setResultFile({model}, {lua_string(str(mat))}, 1), \"oms_setResultFile\")",
             f"check(oms_setStopTime({model}, {float(stop_time)!r}), \"oms_setStopTime\")",
             f"check(oms_setFixedStepSize(system, {float(step)!r}), \"oms_setFixedStepSize\")",
             f"check(oms_instantiate({model}), \"oms_instantiate\")"]
    lines += [_lua_setter(name, value) for name, value in values.items()]
    lines += [f"check(oms_initialize({model}), \"oms_initialize\")",
              f"check(oms_simulate({model}), \"oms_simulate\")",
              f"check(oms_terminate({model}), \"oms_terminate\")",
              f"check(oms_delete({model}), \"oms_delete\")",
              f"print({lua_string(LUA_DONE)})", ""]
    script.write_text("\n".join(lines))
    with tempfile.TemporaryDirectory(prefix="omsimulator-") as work:   # its temporary folders
        proc = _run([str(exe), str(script)], what="OMSimulator", timeout=timeout, env=env, cwd=Path(work))
    log = proc.stdout + proc.stderr
    out.with_suffix(".log").write_text(log)
    errors = [line for line in log.splitlines()
              if line.startswith("error:") or any(w in line for w in FAILING_WARNINGS)]
    for text, count in expected_errors.items():
        matching = [line for line in errors if text in line]
        if len(matching) == count:
            errors = [line for line in errors if text not in line]
    if errors or LUA_DONE not in proc.stdout:
        raise HostError(f"OMSimulator logged errors running {script}:\n" + "\n".join(errors)
                        + f"\nstderr:\n{proc.stderr[-4000:]}\nstdout:\n{proc.stdout[-4000:]}")
    if not mat.is_file():
        raise HostError(f"OMSimulator wrote no result file {mat}:\n{log[-4000:]}")
    table = read_omsimulator_mat(mat)
    write_csv(table, out)
    return table


def ssp_system(ssp: Path) -> tuple[str, dict[str, str]]:
    """The name of the SSP's system and its String parameter bindings (``COMPONENT.VAR`` -> value,
    the inline ones of each component)."""
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    with zipfile.ZipFile(ssp) as z:
        root = ElementTree.fromstring(z.read("SystemStructure.ssd"))
    system = root.find("ssd:System", ns)
    if system is None or not system.get("name"):
        raise HostError(f"{ssp}: no named ssd:System")
    strings: dict[str, str] = {}
    for component in system.iterfind("ssd:Elements/ssd:Component", ns):
        for parameter in component.iterfind(".//ssv:Parameter", ns):
            value = parameter.find("ssv:String", ns)
            if value is not None:
                strings[f"{component.get('name')}.{parameter.get('name')}"] = value.get("value", "")
    return str(system.get("name")), strings


def run_omsimulator_ssp(ssp: Path, *, stop_time: float, step: float, out: Path,
                        set_after_instantiate: dict[str, Value] | None = None, timeout: float = TIMEOUT,
                        env: Mapping[str, str] | None = None, apply_strings: bool = True) -> np.ndarray:
    """Run the SSP in OMSimulator (its fixed-step master, step ``step``) to ``stop_time``, and
    return the result (every signal, named ``MODEL.SYSTEM.COMPONENT.VAR``) as a structured array,
    also written to ``out`` as CSV.

    OMSimulator 3.0 imports an SSP only when its ``ssd:System`` carries OMSimulator's annotation,
    and does not apply String parameter bindings (it logs an error for each): every inline String
    binding of the SSD is set after instantiation (unless not ``apply_strings``: the SSP as a user
    imports it), then ``set_after_instantiate`` (``COMPONENT.VAR`` -> value, the Lua setter by the
    value's type). Any other error that OMSimulator logs raises
    :class:`HostError`, as does an SSD that fails its SSP schema validation, a failed call, a
    non-zero exit or a run longer than ``timeout``."""
    system, strings = ssp_system(ssp)
    values: dict[str, Value] = {**(strings if apply_strings else {}), **(set_after_instantiate or {})}
    setup = (f"local model, status = oms_importFile({lua_string(str(Path(ssp).resolve()))})\n"
             "check(status, \"oms_importFile\")")
    return _run_lua(setup, "model", system, stop_time=stop_time, step=step, out=out, values=values,
                    expected_errors={STRING_BINDING_ERROR: len(strings)} if strings else {},
                    timeout=timeout, env=env)


def run_omsimulator_fmu(fmu: Path, *, stop_time: float, step: float, out: Path,
                        set_after_instantiate: dict[str, Value] | None = None, timeout: float = TIMEOUT,
                        env: Mapping[str, str] | None = None,
                        expected_errors: Mapping[str, int] | None = None) -> np.ndarray:
    """Run one co-simulation FMU alone in OMSimulator (as component ``fmu`` of the system
    ``root`` of the model ``model``), like :func:`run_omsimulator_ssp`; the keys of
    ``set_after_instantiate`` are the FMU's variable names; ``expected_errors``: error lines the
    FMU logs that do not fail the run (text -> how many times)."""
    setup = ("local model = \"model\"\n"
             "check(oms_newModel(model), \"oms_newModel\")\n"
             "check(oms_addSystem(model .. \".root\", oms_system_wc), \"oms_addSystem\")\n"
             f"check(oms_addSubModel(model .. \".root.fmu\", {lua_string(str(Path(fmu).resolve()))}), "
             "\"oms_addSubModel\")")
    values = {f"fmu.{name}": value for name, value in (set_after_instantiate or {}).items()}
    return _run_lua(setup, "model", "root", stop_time=stop_time, step=step, out=out, values=values,
                    expected_errors=expected_errors or {}, timeout=timeout, env=env)


def _version(exe: Path) -> tuple[bool, str]:
    """Whether ``exe --version`` runs, and its first line (or why not)."""
    try:
        proc = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60,
                              stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as err:
        return False, f"{exe} does not run: {err}"
    lines = (proc.stdout + proc.stderr).strip().splitlines()
    if proc.returncode != 0:
        return False, f"{exe} --version exited with {proc.returncode}: {' '.join(lines)[-500:]}"
    return True, lines[0] if lines else ""


def main() -> int:
    """Make both hosts ready and say where they are; 1 when one cannot be had or does not run."""
    failed = 0
    for name, found in (("fmusim", locate_fmusim()), ("OMSimulator", locate_omsimulator())):
        runs, text = (False, found) if isinstance(found, str) else _version(found)
        if runs:
            print(f"{name}: {found} ({text})")
        else:
            print(f"{name}: {text}", file=sys.stderr)
            failed += 1
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())


def run_ecos_ssp(ssp: Path, *, stop_time: float, step: float, parameter_set: str | None = None,
                 signal: str = "pantograph::contact_force") -> np.ndarray:
    """``signal`` at every communication point (the start included) of ecos's fixed-step run of
    ``ssp`` to ``stop_time``, initialized with ``parameter_set`` (None: its default ``init()``).
    ecospy needs Debian's libtbb12: without it, :func:`require` (a failure in CI)."""
    try:
        from ecospy import EcosSimulation
    except (ImportError, OSError) as err:
        require(f"ecospy cannot be loaded here (it needs Debian's libtbb12): {err}")
    sim = EcosSimulation(ssp_path=str(ssp), step_size=step)
    try:
        sim.init() if parameter_set is None else sim.init(parameter_set=parameter_set)
        values = [sim.get_real(signal)]
        for _ in range(int(round(stop_time / step))):
            sim.step()
            values.append(sim.get_real(signal))
        sim.terminate()
    finally:
        sim.free()
    return np.array(values)
