"""The package as a user installs it: a wheel built from the repository, installed in a new
environment, builds its FMUs (outside site-packages) and runs them from a folder outside the checkout.

The new environment takes its dependencies from this one through a .pth file of plain folder
entries: nothing is downloaded, and the .pth files of those folders (the editable finder of a
checkout among them) are not run, so what is imported is the installed wheel, which the test checks.
"""
import json
import os
import shutil
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

from models.catenary import compiled
from tests.helpers import ROOT

pytestmark = [pytest.mark.slow, pytest.mark.fmu]

FMU_NAMES = {"PantocatCatenary.fmu", "PantocatPantograph.fmu", "PantocatVehicle.fmu"}
#: what a copy of the checkout to build from leaves out (build/ is the checkout's FMU folder too)
NOT_SOURCES = shutil.ignore_patterns(".git", ".venv", "build", "dist", "results", "__pycache__", ".pytest_cache",
                                     ".mypy_cache", ".ruff_cache", "*.egg-info")


def _run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600, **kw)


def _have_build_requirements(pyproject: Path) -> bool:
    """Whether this environment satisfies the build system's requirements (the wheel is then built
    without fetching them)."""
    from packaging.requirements import Requirement
    for line in tomllib.loads(pyproject.read_text(encoding="utf-8"))["build-system"]["requires"]:
        req = Requirement(line)
        try:
            if not req.specifier.contains(metadata.version(req.name), prereleases=True):
                return False
        except metadata.PackageNotFoundError:
            return False
    return True


def _build_wheel(src: Path, dist: Path) -> Path:
    """A wheel of ``src`` in ``dist``, as ``pip wheel`` builds it (with this environment's
    setuptools where it will do, else in pip's isolated build environment)."""
    base = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, src]
    errors = []
    for extra in ((["--no-build-isolation"],) if _have_build_requirements(src / "pyproject.toml") else ()) + ([],):
        proc = _run(base[:4] + extra + base[4:])
        if proc.returncode == 0:
            break
        errors.append(proc.stderr[-3000:])
    wheels = list(dist.glob("pantocat-*.whl"))
    assert len(wheels) == 1, errors
    return wheels[0]


def _dependency_folders() -> list[str]:
    """This environment's site-packages folders (their packages, not their .pth files)."""
    folders = [p for p in sys.path if Path(p).name in ("site-packages", "dist-packages") and Path(p).is_dir()]
    assert folders, sys.path
    return list(dict.fromkeys(folders))


def _clean_env(**changes: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}   # no PYTHONPATH to the checkout
    return {**env, **changes}


def test_the_installed_wheel_builds_and_runs_the_fmus_outside_the_checkout(tmp_path):
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=NOT_SOURCES)    # pip builds in the tree: not in the checkout
    wheel = _build_wheel(src, tmp_path / "dist")
    version = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]

    venv = tmp_path / "venv"
    proc = _run([sys.executable, "-m", "venv", venv])
    assert proc.returncode == 0, proc.stderr
    python = venv / ("Scripts" if os.name == "nt" else "bin") / ("python.exe" if os.name == "nt" else "python")
    site = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"]).stdout.strip())
    assert site.is_dir() and site.is_relative_to(venv)
    proc = _run([python, "-m", "pip", "install", "-q", "--no-deps", "--no-index", wheel], env=_clean_env())
    assert proc.returncode == 0, proc.stderr
    # after the install: pip would take a pantocat installed here for the one it is asked to install
    (site / "_pantocat_test_dependencies.pth").write_text("\n".join(_dependency_folders()) + "\n")

    work = tmp_path / "elsewhere"         # a user's folder, outside the checkout
    work.mkdir()
    cache = tmp_path / "cache"
    # the compiled kernels' cache is shared (it is keyed on their source text); the FMUs' is not
    env = _clean_env(XDG_CACHE_HOME=str(cache), PANTOCAT_CACHE_DIR=str(compiled.cache_dir()))

    probe = _run([python, "-c", "import json, sys, fmus, master, models, master.fmu as f; print(json.dumps("
                  "{'master': master.__file__, 'models': models.__file__, 'fmus': list(fmus.__path__), "
                  "'path': sys.path, 'finders': [type(x).__name__ for x in sys.meta_path], "
                  "'build': str(f.DEFAULT_BUILD_DIR), 'sources': [str(p) for p in f.FMU_SOURCES.values()]}))"],
                 cwd=work, env=env)
    assert probe.returncode == 0, probe.stderr
    seen = json.loads(probe.stdout)
    for name in ("master", "models"):
        assert Path(seen[name]).is_relative_to(site), seen[name]
    assert Path(seen["fmus"][0]).is_relative_to(site), seen["fmus"]     # a namespace: others may follow
    assert all(Path(p).is_relative_to(site) and Path(p).is_file() for p in seen["sources"]), seen["sources"]
    assert str(ROOT) not in {str(Path(p).resolve()) for p in seen["path"] if p}, seen["path"]
    assert not any("Editable" in name for name in seen["finders"]), seen["finders"]
    build = Path(seen["build"])
    assert build.is_relative_to(cache / "pantocat" / "fmus" / version), build

    out = tmp_path / "r"
    # past the first inner support (60 m), in a section of the travelled part (the default one,
    # the line without two spans at each end, is left only by longer runs)
    proc = _run([python, "-m", "master", "run", "--dropper", "rod", "--preset", "en50318-2002", "--duration", "0.8",
                 "--section", "0:65", "--out", out], cwd=work, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "contact force" in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["inputs"]["dropper_model"] == "rod"
    assert summary["inputs"]["solver"].startswith("co-simulation")
    assert 50.0 < summary["contact_force"]["mean"] < 300.0
    assert not (work / "results").exists()

    assert {p.name for p in build.glob("*.fmu")} == FMU_NAMES
    assert not list(venv.rglob("*.fmu")), "FMUs were written into the environment"
    assert not any(build.is_relative_to(folder) for folder in _dependency_folders()), build

    # up to date: build-fmus leaves them; after a change of an installed source it rebuilds them
    built = {p.name: p.stat().st_mtime_ns for p in build.glob("*.fmu")}
    proc = _run([python, "-m", "master", "build-fmus"], cwd=work, env=env)
    assert proc.returncode == 0, proc.stderr
    assert {Path(line.split(": ", 1)[1]) for line in proc.stdout.splitlines()} == {build / n for n in FMU_NAMES}
    assert {p.name: p.stat().st_mtime_ns for p in build.glob("*.fmu")} == built
    common = site / "fmus" / "fmu_common.py"
    later = max(built.values()) + 10**9
    os.utime(common, ns=(later, later))
    proc = _run([python, "-m", "master", "build-fmus"], cwd=work, env=env)
    assert proc.returncode == 0, proc.stderr
    assert all(p.stat().st_mtime_ns > built[p.name] for p in build.glob("*.fmu"))
