"""The compiled kernels' cache (models/catenary/compiled.py) shared by the project's runs and the
FMUs' copy of the physics package (pantocat_models): a foreign Python host, one without this
project installed, runs the catenary FMU on the compiled step whatever the project's runs cached
before, and the project's runs still load theirs."""
import json
import math
import os
import subprocess
import sys
import sysconfig

import pytest

from master.fmu import FMU_SOURCES
from tests.helpers import ROOT, short_line

pytestmark = pytest.mark.fmu

#: the kernels of models/catenary/kernels.py that the steppers call
KERNELS = ("solve_unit", "solve", "advance", "offsets", "element_forces", "predict", "influence_rows",
           "add_columns", "add_rows", "solve_lcp", "exchange")

#: the project's own run: every kernel loaded (or compiled) as models.catenary.kernels
PROJECT_RUN = f"""
import json
from models.catenary import compiled
kernels = compiled.load(every_kernel=True)
stats = [getattr(kernels, name).stats for name in {KERNELS!r}]
print(json.dumps({{"misses": sum(sum(s.cache_misses.values()) for s in stats),
                   "hits": sum(sum(s.cache_hits.values()) for s in stats)}}))
"""

#: a foreign host (python -I -S: the venv's packages on the path without their .pth files, so
#: without the project's editable install): the catenary FMU freshly extracted with zipfile, through
#: fmpy, logging on; the FMU runs in this interpreter, whose modules then show which step it took
FOREIGN_HOST = """
import json, sys, tempfile, zipfile
sys.path.extend({site!r})
try:
    import models
    project = models.__file__
except ModuleNotFoundError:
    project = None
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

folder = tempfile.mkdtemp(dir={work!r})
with zipfile.ZipFile({fmu!r}) as z:
    z.extractall(folder)
md = read_model_description(folder)
vr = {{v.name: v.valueReference for v in md.modelVariables}}
messages = []
def logger(env, name, status, category, message):
    messages.append([status, message.decode("utf-8", "replace")])
callbacks = fmi2CallbackFunctions()
callbacks.logger = fmi2CallbackLoggerTYPE(logger)
callbacks.allocateMemory = defaultCallbacks.allocateMemory
callbacks.freeMemory = defaultCallbacks.freeMemory
fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="cat")
fmu.instantiate(callbacks=callbacks, loggingOn=True)
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.setString([vr["preset"]], [{preset!r}])
h, x0, v = {h!r}, {x0!r}, {v!r}
fmu.setReal([vr["position"], vr["speed"]], [x0, v])
fmu.exitInitializationMode()
try:
    for n in range(5):
        fmu.setReal([vr["position"], vr["contact_force"]], [x0 + v * n * h, 100.0])
        fmu.doStep(currentCommunicationPoint=n * h, communicationStepSize=h)
    wire = fmu.getReal([vr["wire_height"]])[0]
except Exception as err:
    wire = repr(err)
compiled = sys.modules["pantocat_models.catenary.compiled"]
kernels = compiled._loaded
stats = [getattr(kernels, name).stats for name in {kernels!r}] if kernels is not None else []
report = {{"project": project, "messages": messages, "wire": wire,
          "kernels": getattr(kernels, "__name__", None),
          "misses": sum(sum(s.cache_misses.values()) for s in stats),
          "hits": sum(sum(s.cache_hits.values()) for s in stats)}}
fmu.terminate()
fmu.freeInstance()
print("REPORT", json.dumps(report))
"""


def _run(args, env, cwd):
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600, env=env, cwd=cwd)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def _project_run(env, cwd):
    out = _run([sys.executable, "-c", PROJECT_RUN], dict(env, PYTHONPATH=str(ROOT)), cwd)
    return json.loads(out.strip().splitlines()[-1])


def _cache_files(cache):
    return {str(p.relative_to(cache)): (p.stat().st_mtime_ns, p.stat().st_size) for p in cache.rglob("*")
            if p.is_file()}


def test_a_foreign_host_runs_the_compiled_step_from_the_cache_after_the_projects_runs(tmp_path):
    """With one kernel cache: build-fmus, then a run of the project (kernels as ``models``), then the
    catenary FMU in a Python without the project: its copy (``pantocat_models``) loads every kernel
    it calls from the cache, compiles none, writes nothing and logs no warning; the project's next
    run still loads all of its kernels from the cache."""
    cache = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "PANTOCAT_"))}
    env["PANTOCAT_CACHE_DIR"] = str(cache)
    # built in a process of its own: this one may have imported the kernels already, from another cache
    build = f"from master.fmu import build_fmus; build_fmus({str(tmp_path / 'fmus')!r}, force=True)"
    _run([sys.executable, "-c", build], dict(env, PYTHONPATH=str(ROOT)), tmp_path)
    fmus = {name: tmp_path / "fmus" / f"{name}.fmu" for name in FMU_SOURCES}

    first = _project_run(env, tmp_path)
    assert first["misses"] == 0 and first["hits"] > 0             # build-fmus compiled them

    preset = short_line(**{"simulation.start_position": 60.0})
    (tmp_path / "line.toml").write_text(preset.to_toml())
    site = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    code = FOREIGN_HOST.format(site=site, work=str(tmp_path), fmu=str(fmus["PantocatCatenary"]),
                               preset=str(tmp_path / "line.toml"), h=preset.simulation.time_step, x0=60.0,
                               v=preset.simulation.speed, kernels=KERNELS)
    before = _cache_files(cache)
    out = _run([sys.executable, "-I", "-S", "-c", code], env, tmp_path)
    report = json.loads(next(line for line in out.splitlines() if line.startswith("REPORT "))[7:])
    assert report["project"] is None                               # the project is not importable there
    warnings = [text for status, text in report["messages"] if status != 0]
    assert warnings == [], warnings
    assert not any("unavailable" in text or "numpy step" in text for _, text in report["messages"])
    assert report["kernels"] == "pantocat_models.catenary.kernels"  # the compiled step, the FMU's copy
    assert report["misses"] == 0 and report["hits"] > 0            # every kernel called came from the cache
    assert _cache_files(cache) == before                           # and nothing was compiled or rewritten
    assert isinstance(report["wire"], float) and math.isfinite(report["wire"]), report["wire"]

    again = _project_run(env, tmp_path)
    assert again == first
