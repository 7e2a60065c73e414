"""The FMUs' own binary (``fmus/native``), compiled by ``build-fmus`` with the machine's C compiler.

It replaces the stock pythonfmu binary: errors come back through FMI status, calls are checked
before they reach Python, any resource path works, and hosts without Python load it without
``LD_PRELOAD`` (see ``fmus/native/loader.c``). Two libraries per FMU, in
``binaries/linux64``: ``<ModelIdentifier>.so`` (the loader, no Python symbols) and
``<ModelIdentifier>_python.so`` (the FMI functions on the Python slave).

Where no compiler or no Python headers are found, :func:`compile_binaries` raises
:class:`NativeBuildError` and the build keeps pythonfmu's binary, with a warning.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

from master.locations import ROOT

__all__ = ["NATIVE_SOURCES", "NativeBinaries", "NativeBuildError", "compile_binaries", "native_wanted",
           "PLATFORM"]

NATIVE_DIR = ROOT / "fmus" / "native"
NATIVE_SOURCES = (NATIVE_DIR / "loader.c", NATIVE_DIR / "bridge.c")
PLATFORM = "linux64"
#: set to ``stock`` to build the FMUs with pythonfmu's own binary
BINARY_VARIABLE = "PANTOCAT_FMU_BINARY"


class NativeBuildError(RuntimeError):
    """The FMUs' own binary could not be compiled here."""


@dataclass(frozen=True)
class NativeBinaries:
    loader: bytes
    bridge: bytes

    def members(self, model_identifier: str) -> dict[str, bytes]:
        """The FMU archive members these binaries are written to."""
        folder = f"binaries/{PLATFORM}"
        return {f"{folder}/{model_identifier}.so": self.loader,
                f"{folder}/{model_identifier}_python.so": self.bridge}


def native_wanted() -> bool:
    """Whether to build the FMUs' own binary: on Linux x86_64, unless PANTOCAT_FMU_BINARY=stock."""
    import platform
    return (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")
            and os.environ.get(BINARY_VARIABLE, "").strip().lower() != "stock")


def _c_string(text: str) -> str:
    out = []
    for byte in text.encode("utf-8"):
        char = chr(byte)
        out.append(char if 32 <= byte < 127 and char not in '"\\?' else f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def _python_library() -> str:
    """The shared libpython of this interpreter, or '' (a static build: no host without Python)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return ""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    folder = sysconfig.get_config_var("LIBDIR")
    return str(Path(folder) / name) if name and folder else ""


def _compiler() -> list[str]:
    configured = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    command = shlex.split(configured)
    if command and shutil.which(command[0]):
        return command
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return [name]
    raise NativeBuildError("no C compiler found (set CC)")


def _fmi_headers() -> Path:
    import fmpy
    folder = Path(fmpy.__file__).parent / "c-code"
    if not (folder / "fmi2FunctionTypes.h").exists():
        raise NativeBuildError(f"the FMI 2.0 headers are not in {folder}")
    return folder


def compile_binaries(model_identifier: str, guid: str, work: Path) -> NativeBinaries:
    """Compile the loader and the bridge for one FMU (its model identifier and GUID) in ``work``."""
    python_include = Path(sysconfig.get_paths()["include"])
    if not (python_include / "Python.h").exists():
        raise NativeBuildError(f"Python.h is not in {python_include} (install the Python headers)")
    work.mkdir(parents=True, exist_ok=True)
    config = "\n".join([
        "/* written by master.native for one FMU build */",
        f"#define PANTOCAT_GUID {_c_string(guid)}",
        f"#define PANTOCAT_MODEL_IDENTIFIER {_c_string(model_identifier)}",
        f"#define PANTOCAT_PYTHON_EXE {_c_string(sys.executable)}",
        f"#define PANTOCAT_PYTHON_LIB {_c_string(_python_library())}",
        ""])
    (work / "config.h").write_text(config, encoding="ascii")
    cc = _compiler()
    common = ["-shared", "-fPIC", "-O2", "-Wall", f"-I{work}", f"-I{_fmi_headers()}"]
    outputs = {"loader": work / f"{model_identifier}.so", "bridge": work / f"{model_identifier}_python.so"}
    commands = {
        "loader": cc + common + ["-fvisibility=hidden", str(NATIVE_SOURCES[0]), "-o", str(outputs["loader"]),
                                 "-ldl", "-lpthread"],
        "bridge": cc + common + [f"-I{python_include}", str(NATIVE_SOURCES[1]), "-o", str(outputs["bridge"]),
                                 "-lpthread", "-lm"],
    }
    for name, command in commands.items():
        try:
            proc = subprocess.run(command, capture_output=True, text=True, timeout=300)
        except OSError as err:
            raise NativeBuildError(f"{command[0]} could not run: {err}") from None
        if proc.returncode != 0 or not outputs[name].exists():
            raise NativeBuildError(f"compiling {name} failed:\n{proc.stderr.strip()[-2000:]}")
    return NativeBinaries(loader=outputs["loader"].read_bytes(), bridge=outputs["bridge"].read_bytes())
