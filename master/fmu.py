"""Building the FMUs and hosting them with fmpy.

``build_fmus`` runs ``pythonfmu build`` in a subprocess (the build imports and instantiates the
slave class, which must not happen inside the caller's interpreter), bundles the ``models`` package
into each FMU's resources, declares the true output dependencies in the model description (every
output is computed at the communication point from the state, none depends directly on an input),
and replaces pythonfmu's binary by the FMUs' own (:mod:`master.native`; pythonfmu's is kept, with a
warning, where it cannot be compiled). FMU instances are owned by :class:`FmuInstance`, a context
manager; after an fmi2Fatal the instance is never called again.
"""
from __future__ import annotations

import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Callable, Sequence
from pathlib import Path
from xml.etree import ElementTree

from master.errors import FmiStatus, FmuError
from master.files import private_temp_dir
from master.locations import ROOT, default_build_dir
from master.model_description import declare_units
from master.native import NATIVE_SOURCES, NativeBinaries, NativeBuildError, compile_binaries, native_wanted
from models import interface

_log = logging.getLogger(__name__)

__all__ = ["FmuError", "FmuInstance", "build_fmus", "fmus_up_to_date", "DEFAULT_BUILD_DIR"]

# the FMU wrappers are installed with the packages (pyproject.toml), so ROOT holds them in a
# checkout and in an installed package alike (master.locations)
FMU_SOURCES = {"PantocatCatenary": ROOT / "fmus" / "catenary" / "catenary_fmu.py",
               "PantocatPantograph": ROOT / "fmus" / "pantograph" / "pantograph_fmu.py",
               "PantocatVehicle": ROOT / "fmus" / "vehicle" / "vehicle_fmu.py"}
FMU_COMMON = ROOT / "fmus" / "fmu_common.py"    # bundled with every FMU
#: build/fmus in a checkout, a per-user cache folder for an installed package (never site-packages)
DEFAULT_BUILD_DIR = default_build_dir()
UNITS = {unit.model_identifier: unit for unit in interface.UNITS}


def _sources() -> list[Path]:
    files = [p for p in (ROOT / "models").rglob("*") if p.suffix in (".py", ".toml")]
    here = Path(__file__)
    return files + list(FMU_SOURCES.values()) + [FMU_COMMON, here, *NATIVE_SOURCES, here.with_name("native.py"),
                                                 here.with_name("model_description.py")]


def fmus_up_to_date(build_dir: Path = DEFAULT_BUILD_DIR) -> bool:
    newest = max(p.stat().st_mtime for p in _sources())
    fmus = [build_dir / f"{name}.fmu" for name in FMU_SOURCES]
    return all(f.exists() and f.stat().st_mtime >= newest for f in fmus)


def build_fmus(build_dir: Path = DEFAULT_BUILD_DIR, force: bool = False) -> dict[str, Path]:
    """Build both FMUs into ``build_dir`` (skipped when newer than every source, unless ``force``)."""
    build_dir = Path(build_dir)
    out = {name: build_dir / f"{name}.fmu" for name in FMU_SOURCES}
    if not force and fmus_up_to_date(build_dir):
        return out
    for script in FMU_SOURCES.values():
        if not script.exists():
            raise FileNotFoundError(f"FMU source {script} is missing: build from a checkout of the repository")
    build_dir.mkdir(parents=True, exist_ok=True)
    for name, script in FMU_SOURCES.items():
        with tempfile.TemporaryDirectory() as tmp:
            stage = Path(tmp) / "stage"
            sources = _stage(stage, script)
            env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(stage), os.environ.get("PYTHONPATH", "")]))
            cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(sources[0]), *map(str, sources[1:]),
                   "-d", tmp, "--handle-state", "--serialize-state", "--no-variable-step"]
            proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
            built = Path(tmp) / f"{name}.fmu"
            if proc.returncode != 0 or not built.exists():
                raise FmuError(f"building {name} failed", messages=[proc.stderr.strip()[-2000:]])
            _finish(built, name, Path(tmp) / "native")
            partial = out[name].with_suffix(".fmu.partial")       # same folder: the rename is atomic
            shutil.copyfile(built, partial)
            os.replace(partial, out[name])
    _compile_kernels()
    return out


def _compile_kernels() -> None:
    """Compile the catenary's kernels now, once per machine, so that no first run pays for it:
    for the project's runs (``models``) here, and for the FMUs' copy (:data:`BUNDLED_PACKAGE`,
    cached apart: models/catenary/compiled.py) in a subprocess that imports it from a staging
    like the FMUs'."""
    from models.catenary import compiled
    if compiled.load(every_kernel=True) is None:
        return                                  # switched off, or numba fails here (it warned)
    with tempfile.TemporaryDirectory() as tmp:
        stage = Path(tmp) / "stage"
        _stage(stage, FMU_SOURCES["PantocatCatenary"])
        code = (f"import sys; from {BUNDLED_PACKAGE}.catenary import compiled; "
                "sys.exit(compiled.load(every_kernel=True) is None)")
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(stage), os.environ.get("PYTHONPATH", "")]))
        proc = subprocess.run([sys.executable, "-c", code], cwd=tmp, env=env, capture_output=True,
                              text=True)
    if proc.returncode != 0:
        _log.warning("the FMUs' copy of the catenary kernels was not compiled (their first instance will "
                     "compile them): %s", proc.stderr.strip()[-1000:])


#: the name the physics package has inside the FMUs: a host's own package named ``models`` (a
#: common name) is then no obstacle, and the FMUs never run a host's copy of ours
BUNDLED_PACKAGE = "pantocat_models"
_MODELS_NAME = re.compile(r"\bmodels(?=[. ])")


def _bundled(text: str) -> str:
    """Python source with the package ``models`` renamed to :data:`BUNDLED_PACKAGE` in its imports
    and in module-path strings."""
    out = []
    for line in text.splitlines(keepends=True):
        stripped = line.lstrip()
        if stripped.startswith(("from models", "import models")) or '"models.' in line:
            line = _MODELS_NAME.sub(BUNDLED_PACKAGE, line)
        out.append(line)
    return "".join(out)


def _stage(stage: Path, script: Path) -> list[Path]:
    """The FMU's sources in ``stage``, imports renamed: the wrapper script, the physics package as
    :data:`BUNDLED_PACKAGE` and the common module."""
    stage.mkdir()
    package = stage / BUNDLED_PACKAGE
    shutil.copytree(ROOT / "models", package, ignore=shutil.ignore_patterns("__pycache__"))
    for path in package.rglob("*.py"):
        path.write_text(_bundled(path.read_text(encoding="utf-8")), encoding="utf-8")
    for source in (script, FMU_COMMON):
        (stage / source.name).write_text(_bundled(source.read_text(encoding="utf-8")), encoding="utf-8")
    return [stage / script.name, package, stage / FMU_COMMON.name]


def rewrite_fmu(source: Path, out: Path, edit: Callable[[ElementTree.Element, dict[str, bytes]], None]) -> Path:
    """Write ``source`` (an FMU) to ``out`` changed by ``edit(root, members)``, which changes the
    parsed modelDescription.xml ``root`` and any other archive member (name -> bytes) in place;
    ``out`` is written beside itself and renamed (it may be ``source``): never half-written."""
    with zipfile.ZipFile(source) as zin:
        members = {i.filename: zin.read(i.filename) for i in zin.infolist()}
    root = ElementTree.fromstring(members["modelDescription.xml"])
    edit(root, members)
    members["modelDescription.xml"] = ElementTree.tostring(root, encoding="utf-8", xml_declaration=True)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(f".{out.name}.partial")
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
            for name, data in members.items():
                zout.writestr(name, data)
        os.replace(partial, out)
    finally:
        partial.unlink(missing_ok=True)
    return out


def _finish(fmu: Path, model_identifier: str, work: Path) -> None:
    """Rewrite the built FMU: modelDescription.xml with outputs that depend on no input directly
    (dependencies=""), the units and enumerations of :mod:`models.interface`, and the FMUs' own
    binary in place of pythonfmu's where it compiles here."""
    def edit(root: ElementTree.Element, members: dict[str, bytes]) -> None:
        outputs = root.find("ModelStructure/Outputs")
        if outputs is not None:
            for unknown in outputs.findall("Unknown"):
                unknown.set("dependencies", "")
        declare_units(root, UNITS[model_identifier])
        binaries = _native_binaries(model_identifier, root.get("guid", ""), work)
        if binaries is not None:
            members.update(binaries.members(model_identifier))

    rewrite_fmu(fmu, fmu, edit)


def _native_binaries(model_identifier: str, guid: str, work: Path) -> NativeBinaries | None:
    if not native_wanted():
        return None
    try:
        return compile_binaries(model_identifier, guid, work)
    except NativeBuildError as err:
        _log.warning("%s keeps pythonfmu's binary (errors are then only logged, and hosts without "
                     "Python need LD_PRELOAD): %s", model_identifier, err)
        return None


def _text(message: bytes | None) -> str:
    """A log message as the FMU passed it: the FMUs' own binary doubles each '%' (the message is
    the logger's format string)."""
    return message.decode("utf-8", "replace").replace("%%", "%") if message else ""


def _status_name(status: int | None) -> str:
    try:
        return f"fmi2{FmiStatus(status).name.capitalize()}" if status is not None else "an error"
    except ValueError:
        return f"status {status}"


class FmuInstance:
    """One instance of an FMU in this process (fmpy ``FMU2Slave``), as a context manager.

    Values are read and written by variable name; log messages are kept in ``messages``.
    """

    def __init__(self, path: Path, instance_name: str, unzip_dir: str | Path | None = None):
        """``unzip_dir``: the FMU already extracted there (kept on close), e.g. once per worker
        process of a sweep; by default the FMU is extracted to a temporary folder removed on close."""
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        self.path = Path(path)
        self.messages: list[str] = []
        self.fatal = False
        self._instantiated = False
        self._terminated = False
        self._own_dir = unzip_dir is None
        # made before the extraction: an interrupt or a failure in it leaves no folder behind
        self._dir = str(private_temp_dir("fmu")) if self._own_dir else str(unzip_dir)
        try:
            try:
                self.md = read_model_description(str(self.path))
                if self._own_dir:
                    extract(str(self.path), unzipdir=self._dir)
            except Exception as err:        # noqa: BLE001 - a broken or foreign file: one message
                raise FmuError(f"{self.path} cannot be read as an FMU ({type(err).__name__}: {err}); build the "
                               f"FMUs again (python -m master build-fmus --out {self.path.parent} --force)") from None
            self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
            self.types = {v.name: v.type for v in self.md.modelVariables}

            def logger(env, name, status, category, message):
                self.messages.append(f"[{status}] {_text(message)}")

            self._callbacks = fmi2CallbackFunctions()
            self._logger = fmi2CallbackLoggerTYPE(logger)
            self._callbacks.logger = self._logger
            self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
            self._callbacks.freeMemory = defaultCallbacks.freeMemory
            try:
                self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=self._dir,
                                       modelIdentifier=self.md.coSimulation.modelIdentifier,
                                       instanceName=instance_name)
            except Exception as err:        # noqa: BLE001 - the library cannot be loaded
                raise FmuError(f"{self.md.modelName}: its binary cannot be loaded ({type(err).__name__}: {err}); "
                               f"build the FMUs again (python -m master build-fmus --out {self.path.parent} "
                               "--force)") from None
        except BaseException:
            self._remove_dir()
            raise

    def _remove_dir(self) -> None:
        if self._own_dir:
            shutil.rmtree(self._dir, ignore_errors=True)

    def __enter__(self) -> FmuInstance:
        try:
            try:
                self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
            except Exception:               # noqa: BLE001 - fmpy's own exception: the FMU logged why
                raise FmuError(f"{self.md.modelName}: fmi2Instantiate failed", FmiStatus.ERROR,
                               self.messages) from None
            self._instantiated = True
            self._bind_fast_calls()
        except BaseException:
            self.close()
            raise
        return self

    def _bind_fast_calls(self) -> None:
        """The hot calls (fmi2DoStep, fmi2SetReal, fmi2GetReal) bound once, with preallocated
        ctypes buffers per list of value references: no per-call array construction or logging
        dispatch. Through ctypes.PyDLL the GIL stays held during the call, which a Python FMU
        (pythonfmu) takes anyway."""
        import ctypes
        lib = ctypes.PyDLL(self.slave.dll._name)      # a second handle: released in close()
        self._pydll = lib
        uint_p, dbl_p = ctypes.POINTER(ctypes.c_uint), ctypes.POINTER(ctypes.c_double)
        self._do_step = lib.fmi2DoStep
        self._do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        self._set_real = lib.fmi2SetReal
        self._set_real.argtypes = [ctypes.c_void_p, uint_p, ctypes.c_size_t, dbl_p]
        self._get_real = lib.fmi2GetReal
        self._get_real.argtypes = [ctypes.c_void_p, uint_p, ctypes.c_size_t, dbl_p]
        for fn in (self._do_step, self._set_real, self._get_real):
            fn.restype = ctypes.c_int
        self._arrays: dict[tuple, tuple] = {}

    def _buffers(self, refs: list[int]):
        key = tuple(refs)
        buf = self._arrays.get(key)
        if buf is None:
            import ctypes
            buf = ((ctypes.c_uint * len(refs))(*refs), (ctypes.c_double * len(refs))())
            self._arrays[key] = buf
        return buf

    def _check(self, what: str, status: int) -> None:
        if status > FmiStatus.WARNING:                   # fmi2Discard, fmi2Error, fmi2Fatal
            if status == FmiStatus.FATAL:
                self.fatal = True
            raise FmuError(f"{self.md.modelName}: {what} returned {_status_name(status)}", status, self.messages)

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        try:
            if self._instantiated and not self.fatal:
                if not self._terminated:
                    try:
                        self.slave.terminate()
                    except Exception as err:              # closing goes on: the instance is freed
                        _log.warning("%s: fmi2Terminate failed while closing: %s; %s", self.md.modelName, err,
                                     "; ".join(self.messages[-3:]))
                self.slave.freeInstance()               # also releases fmpy's handle
                self._release_handle()
        finally:
            self._instantiated = False
            self._remove_dir()

    def _release_handle(self) -> None:
        """Release our handle on the FMU's library too, so that it unloads now, as fmpy intends,
        and not at process exit after Python has shut down (the library's static destructors
        still touch Python objects)."""
        lib = getattr(self, "_pydll", None)
        if lib is not None:
            from fmpy import freeLibrary
            freeLibrary(lib._handle)
            del self._pydll

    def call(self, what: str, fn, *args):
        from fmpy.fmi1 import FMICallException
        try:
            return fn(*args)
        except FMICallException as err:
            status = getattr(err, "status", None)
            if status == FmiStatus.FATAL:
                self.fatal = True
            raise FmuError(f"{self.md.modelName}: {what} returned {_status_name(status)}", status,
                           self.messages) from None

    def set(self, **values) -> None:
        for name, value in values.items():
            if name not in self.vr:
                raise FmuError(f"{self.md.modelName} has no variable {name!r}")
            kind = self.types[name]
            vr = [self.vr[name]]
            if kind == "Real":
                self.call(f"set {name}", self.slave.setReal, vr, [float(value)])
            elif kind in ("Integer", "Enumeration"):
                self.call(f"set {name}", self.slave.setInteger, vr, [int(value)])
            elif kind == "Boolean":
                self.call(f"set {name}", self.slave.setBoolean, vr, [bool(value)])
            else:
                self.call(f"set {name}", self.slave.setString, vr, [str(value)])

    def refs(self, names: list[str]) -> list[int]:
        """Value references of Real variables, to pass to :meth:`set_reals_by_ref`."""
        for n in names:
            if self.types.get(n) != "Real":
                raise FmuError(f"{self.md.modelName} has no Real variable {n!r}")
        return [self.vr[n] for n in names]

    def set_reals_by_ref(self, refs: list[int], values: Sequence[float]) -> None:
        vr, buf = self._buffers(refs)
        buf[:] = values
        self._check("setReal", self._set_real(self.slave.component, vr, len(refs), buf))

    def get_reals_by_ref(self, refs: list[int]) -> list[float]:
        vr, buf = self._buffers(refs)
        self._check("getReal", self._get_real(self.slave.component, vr, len(refs), buf))
        return buf[:]

    def get_reals(self, names: list[str]) -> list[float]:
        return self.call("getReal", self.slave.getReal, [self.vr[n] for n in names])

    def setup(self, parameters: dict, start_inputs: dict | None = None) -> None:
        """setupExperiment, parameters, inputs, initialization mode; raises FmuError when the FMU
        refused its parameters."""
        self.call("setupExperiment", self.slave.setupExperiment, None, 0.0)
        self.call("enterInitializationMode", self.slave.enterInitializationMode)
        self.set(**parameters)
        self.set(**(start_inputs or {}))
        self.call("exitInitializationMode", self.slave.exitInitializationMode)
        errors = [m for m in self.messages if m.startswith("[3]") or m.startswith("[4]")]
        if errors:
            raise FmuError(f"{self.md.modelName} refused its parameters", 3, errors)

    def do_step(self, t: float, h: float) -> None:
        status = self._do_step(self.slave.component, t, h, 1)
        if status > FmiStatus.WARNING:
            self._check(f"doStep at t = {t:g} s", status)

    def get_state(self):
        return self.call("getFMUstate", self.slave.getFMUstate)

    def set_state(self, state) -> None:
        self.call("setFMUstate", self.slave.setFMUstate, state)

    def free_state(self, state) -> None:
        self.call("freeFMUstate", self.slave.freeFMUstate, state)
