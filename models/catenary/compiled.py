"""The compiled catenary step: whether to use it, and where it is cached.

:class:`models.catenary.stepper.CatenaryStepper` runs a whole step as one call of a compiled
kernel (:mod:`models.catenary.kernels`, compiled by numba): the finishing of the step predicted
before (the complementarity problem of the switching elements and the contacts, the responses,
the state update, every element's force) and the prediction of the next (the right-hand side with
the product with M only, the solve, the contact points, the affine response of the co-simulation).
:func:`load` returns that module, or None (with a warning) when numba is missing or fails: the
stepper then keeps its numpy path, which is the reference the kernels are tested against
(``tests/core/test_kernels.py``).

**Compiled once per machine.** numba caches a compiled function beside its source, under a
folder named after the file's directory (and, before numba 0.68, stamped with the file's time and
size). An FMU host extracts an FMU to a new temporary folder each time, so that cache would miss at
every instantiation. The kernels are filed under one folder per user instead (:func:`cache_dir`:
``PANTOCAT_CACHE_DIR``, else ``$XDG_CACHE_HOME/pantocat/numba``, else ``~/.cache/pantocat/numba``),
in a subfolder keyed by the kernels' module name, the hash of their source text and numba's
version (:func:`cache_key`), so an extraction with the same source finds them, whatever its file
times. The module name is in the key because loading a cached function imports the module it
was compiled in (for its globals): the FMUs' copy of this package (``pantocat_models``, see
``master/fmu.py``) and the project's ``models`` have the same source but never share entries, so
a host without the project loads the FMUs' own. ``build-fmus`` compiles them all, for both
(``load(every_kernel=True)``); a run loads those it calls, at their first call. A new source or
numba version makes a new subfolder; old ones may be deleted. ``PANTOCAT_NUMBA=0`` turns the
kernels off.
"""
from __future__ import annotations

import functools
import hashlib
import os
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

#: the environment variable that turns the compiled kernels off (``0``) or on (default)
SWITCH = "PANTOCAT_NUMBA"
#: the environment variable naming the kernels' cache folder
CACHE_DIR = "PANTOCAT_CACHE_DIR"

#: the module of the compiled kernels: ``models.catenary.kernels``, or in the FMUs
#: ``pantocat_models.catenary.kernels``
KERNELS = __name__.rpartition(".")[0] + ".kernels"

_loaded: ModuleType | None = None
_tried = False


class KernelsUnavailable(RuntimeWarning):
    """The compiled kernels cannot be used here (numba missing or failing): the numpy step runs
    instead, the same results, slower. Information rather than a fault (the FMUs log it so)."""


def cache_dir() -> Path:
    """Where the compiled kernels are cached (see the module docstring)."""
    if os.environ.get(CACHE_DIR):
        return Path(os.environ[CACHE_DIR])
    base = Path(os.environ["XDG_CACHE_HOME"]) if os.environ.get("XDG_CACHE_HOME") else Path.home() / ".cache"
    return base / "pantocat" / "numba"


def enabled() -> bool:
    """Whether the compiled kernels are wanted (``PANTOCAT_NUMBA`` is not ``0``)."""
    return os.environ.get(SWITCH, "1").strip().lower() not in ("0", "false", "no", "off")


def load(*, every_kernel: bool = False) -> ModuleType | None:
    """The compiled kernels (:mod:`models.catenary.kernels`), or None when they are switched off
    or numba cannot provide them (a warning says why, once per process).

    A kernel is compiled, or loaded from the cache, at its first call; to find out whether numba
    works, one small kernel is called here. ``every_kernel`` compiles (or loads) them all now, for
    every argument layout the steppers pass: ``build-fmus`` does, so that no run compiles."""
    global _loaded, _tried
    if not enabled():
        return None
    if _tried and not (every_kernel and _loaded is not None):
        return _loaded
    _tried = True
    try:
        _install_locator()
        from models.catenary import kernels
        kernels.warm_up() if every_kernel else kernels.probe()
        _loaded = kernels
    except Exception as err:  # noqa: BLE001 - any failure of numba means the numpy path
        warnings.warn(f"compiled catenary kernels unavailable ({type(err).__name__}: {err}); using the numpy "
                      f"step (set {SWITCH}=0 to silence this)", KernelsUnavailable, stacklevel=2)
        _loaded = None
    return _loaded


def cache_key(module: str, source: str | Path) -> str:
    """The key the compiled code of module ``module``, read from file ``source``, is cached
    under: a hash of the module name, the source text and numba's version (not of the file's
    path or times)."""
    st = os.stat(source)
    return _cache_key(module, str(source), st.st_mtime_ns, st.st_size)


@functools.cache
def _cache_key(module: str, source: str, mtime_ns: int, size: int) -> str:
    # the file's time and size only key this memo (a file rewritten while a process runs is read again)
    import numba
    digest = hashlib.sha256(f"{module}\0{numba.__version__}\0".encode())
    digest.update(Path(source).read_bytes())
    return digest.hexdigest()


def _install_locator() -> None:
    """File the kernels' compiled code under :func:`cache_dir`, in a subfolder named by
    :func:`cache_key` and with that key as the source stamp, whatever folder their source is in;
    numba's own locators stay for every other function (the FMUs' copy of this module installs
    its own, for its own kernels). Must run before :mod:`models.catenary.kernels` is imported:
    numba picks a function's locator when it is decorated."""
    from numba.core import caching

    module = KERNELS

    class ContentCacheLocator(caching._CacheLocator):
        #: the one module whose functions this locator files
        kernels_module = module

        def __init__(self, py_func: Any, py_file: str):
            self._lineno = py_func.__code__.co_firstlineno
            self._key = cache_key(module, py_file)
            self._cache_path = str(cache_dir() / f"{module}-{self._key[:16]}")

        def get_cache_path(self) -> str:
            return self._cache_path

        def get_source_stamp(self) -> str:
            return self._key

        def get_disambiguator(self) -> str:
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> Any:
            if getattr(py_func, "__module__", None) != module or not os.path.isfile(py_file):
                return None
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:                      # not writable: numba's own locators then
                return None
            return self

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl  # type: ignore[attr-defined]  # numba < 0.59
    if not any(getattr(c, "kernels_module", None) == module for c in impl._locator_classes):
        impl._locator_classes = [ContentCacheLocator, *impl._locator_classes]
