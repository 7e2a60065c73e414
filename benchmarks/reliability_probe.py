"""Reliability probe: bad or unusual inputs to every subcommand, and to the FMUs through fmpy; each
beside what a user should get and what happened.

    python -m benchmarks.reliability_probe [--json probe.json] [--fmu-only]

A CLI input passes when the exit status is the expected one, the expected text is on stderr (a
user mistake: one line, no traceback) and no file of the user's changed. An FMU probe passes when
the FMI call that met the problem returned the expected status. Prints the markdown table of
docs/reliability.md (``--fmu-only``: the FMU probes alone).
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.common import ROOT, module_name, parser, write_json

SHORT_CASE = {"simulation.speed_kmh": 300.0, "simulation.start_position": 60.0, "simulation.duration": 1.0}


@dataclass(frozen=True)
class Probe:
    args: str                  # the command line after `python -m master`, with {dir} for the probe folder
    status: int                # the expected exit status
    needle: str = ""           # expected on stderr (status 2: in its one line)
    #: a signal sent once the FMUs are being extracted, after ``delay`` s (the run must leave nothing)
    signal: int = 0
    delay: float = 0.0
    #: the largest file the run may write, bytes (RLIMIT_FSIZE: a full disk while it writes)
    file_limit: int = 0


M = "--monolithic --preset {case}"
PROBES = [
    # output paths: a user's file or folder is never replaced
    Probe("run " + M + " --out {dir}/afile", 2, "not a folder"),
    Probe("run " + M + " --out {dir}/mydata", 2, "other files"),
    Probe("run " + M + " --out {dir}/afile/sub", 2, "is a file"),
    Probe("run " + M + " --out .", 2, "current"),
    Probe("run " + M + " --out /", 2, "root"),
    Probe("run " + M + " --out /proc/x", 2, "cannot be written"),
    Probe("run " + M + " --out {dir}/emptydir", 0),
    Probe("run " + M + " --out {dir}/results-ok", 0),
    Probe("run " + M + " --out {dir}/new/deeper/res", 0),
    Probe("run --preset {case} --build-dir {dir}/afile", 2, "not a folder"),
    Probe("validate en50318 --out {dir}/afile", 2, "not a folder"),
    Probe("validate en50318 --out {dir}/mydata", 2, "other files"),
    Probe("export-ssp --preset {case} --out {dir}/mydata", 2, "is a folder"),
    Probe("export-ssp --preset {case} --out {dir}/afile", 2, "not an SSP"),
    Probe("export-ssp --preset {case} --out {dir}/newdir/case.ssp", 0),
    Probe("build-fmus --out {dir}/afile", 2, "not a folder"),
    Probe("report {dir}/mydata", 2, "not a results folder"),
    Probe("report {dir}/truncated", 2, "cannot be read"),
    Probe("report {dir}/nowhere", 2, "not a results folder"),
    Probe("report {dir}/results-ok --span 0", 2, "span"),
    Probe("report {dir}/results-ok --span 99", 2, "span"),
    Probe("report {dir}/results-ok --span x", 2, "--span"),
    Probe("sweep --out {dir}/afile --duration 0.3", 2, "not a folder"),
    Probe("study --out {dir}/afile --duration 2", 2, "not a folder"),
    # options
    Probe("run --exchange-period nan", 2, "exchange_period"),
    Probe("run --exchange-period inf", 2, "exchange_period"),
    Probe("run --exchange-period -1e-3", 2, "exchange_period"),
    Probe("run --exchange-period 0", 2, "exchange_period"),
    Probe("run --exchange-period 0.0013", 2, "exchange_period"),
    Probe("run --exchange-period 5 --duration 2", 2, "exchange_period"),
    Probe("run --exchange-period abc", 2, "--exchange-period"),
    Probe("run --coupling newton", 2, "--coupling"),
    Probe("run --iterations -1", 2, "--iterations"),
    Probe("run --iterations 1.5", 2, "--iterations"),
    Probe("run --monolithic --coupling jacobi", 2, "--monolithic"),
    Probe("run --monolithic --iterations 2", 2, "--monolithic"),
    Probe("run --monolithic --exchange-period 1e-3", 2, "--monolithic"),
    Probe("run --dropper chain", 2, "--dropper"),
    Probe("run --dropper ROD", 2, "--dropper"),
    Probe("run --preset nowhere", 2, "preset"),
    Probe("run --preset {dir}/nowhere.toml", 2, "nowhere.toml"),
    Probe("run --preset {dir}/latin1.toml", 2, "UTF-8"),
    Probe("run --preset {dir}/bad.toml", 2, "TOML"),
    Probe("run --preset {dir}/unknown-key.toml", 2, "unknown"),
    Probe("run --preset {dir}", 2, "preset"),
    Probe("run --speed 0", 2, "simulation.speed_kmh"),
    Probe("run --speed -300", 2, "simulation.speed_kmh"),
    Probe("run --speed nan", 2, "simulation.speed_kmh"),
    Probe("run --speed 2000", 2, "simulation.speed_kmh"),
    Probe("run --speed 420 --duration 8", 2, "simulation.duration"),
    Probe("run --speed abc", 2, "--speed"),
    Probe("run --duration 0", 2, "simulation.duration"),
    Probe("run --duration -1", 2, "simulation.duration"),
    Probe("run --duration 100", 2, "simulation.duration"),
    Probe("run --duration 0.3", 2, "analysis section"),
    Probe("run --time-step 0.04", 2, "simulation.time_step"),
    Probe("run --time-step -5e-4", 2, "simulation.time_step"),
    Probe("run --time-step 0", 2, "simulation.time_step"),
    Probe("run --time-step 1e-9", 2, "simulation.time_step"),
    Probe("run --section -100:50", 2, "section"),
    Probe("run --section 100:50", 2, "--section"),
    Probe("run --section 5000:6000", 2, "section"),
    Probe("run --section a:b", 2, "--section"),
    Probe("run --section 100", 2, "--section"),
    Probe("run --set", 2, "--set"),
    Probe("run --set foo", 2, "--set"),
    Probe("run --set =3", 2, "--set"),
    Probe("run --set nosuch.param=1", 2, "nosuch"),
    Probe("run --set catenary.contact_wire.tensoin=2e4", 2, "tensoin"),
    Probe("run --set catenary.contact_wire.tension=abc", 2, "catenary.contact_wire.tension"),
    Probe("run --set catenary.contact_wire.tension=-1", 2, "catenary.contact_wire.tension"),
    Probe("run --set catenary.contact_wire.tension=1e-3", 2, "catenary.contact_wire.tension"),
    Probe("run --set catenary.contact_wire.tension=1e9", 2, "catenary.contact_wire.tension"),
    Probe("run --set catenary.contact_wire.mass_per_length=0", 2, "mass_per_length"),
    Probe("run --set catenary.droppers.spring_stiffness=1e-3", 2, "spring_stiffness"),
    Probe("run --set catenary.droppers.axial_stiffness=0", 2, "axial_stiffness"),
    Probe("run --set catenary.line.element_length=1e-4", 2, "element_length"),
    Probe("run --set catenary.line.element_length=0", 2, "element_length"),
    Probe("run --set catenary.line.n_spans=0", 2, "n_spans"),
    Probe("run --set catenary.line.n_spans=2.5", 2, "n_spans"),
    Probe("run --set catenary.line.span_length=1000", 2, "span_length"),
    Probe("run --preset en50318-2002 --set catenary.line.encumbrance=0.3", 2, "encumbrance"),
    Probe("run --set catenary.line.presag=5", 2, "presag"),
    Probe("run --set catenary.line.dropper_positions=[80.0]", 2, "dropper_positions"),
    Probe("run --set catenary.line.dropper_positions=[]", 2, "dropper_positions"),
    Probe("run --set pantograph.static_uplift=1e6", 2, "static_uplift"),
    Probe("run --set pantograph.static_uplift=-5", 2, "static_uplift"),
    Probe("run --set pantograph.masses=[7.2,-1,5.8]", 2, "masses"),
    Probe("run --set pantograph.masses=[7.2]", 2, "pantograph"),
    Probe("run --set pantograph.contact_stiffness=0", 2, "contact_stiffness"),
    Probe("run --set simulation.rho_inf=2", 2, "rho_inf"),
    Probe("run --set simulation.output_step=7e-4", 2, "output_step"),
    Probe("run --set simulation.start_position=5000", 2, "start_position"),
    Probe("run --set simulation.dropper_model=chain", 2, "dropper_model"),
    Probe("run --scheduler x", 2, "--scheduler"),
    Probe("run --quiet --quiet --bogus", 2, "--bogus"),
    Probe("frobnicate", 2, "frobnicate"),
    Probe("", 2, "command"),
    Probe("validate en50317", 2, "en50317"),
    Probe("sweep --speed -5", 2, "--speed"),
    Probe("sweep --speed 250,abc", 2, "--speed"),
    Probe("sweep --speed ,", 2, "--speed"),
    Probe("sweep --dropper rod,chain", 2, "--dropper"),
    Probe("sweep --workers 0", 2, "--workers"),
    Probe("sweep --workers 2 --scheduler tcp://x:1", 2, "--scheduler"),
    Probe("sweep --set foo=1,2", 2, "foo"),
    Probe("sweep --set simulation.speed_kmh=250 --speed 300", 2, "simulation.speed_kmh"),
    Probe("sweep --preset , --duration 0.3", 2, "preset"),
    Probe("study --speeds 0", 2, "--speeds"),
    Probe("study --kid -1", 2, "--kid"),
    Probe("study --wohler-exponent 0", 2, "--wohler-exponent"),
    Probe("study --preset nowhere", 2, "nowhere"),
    Probe("study --duration 0.5", 2, "duration"),
    Probe("export-ssp --preset nowhere", 2, "nowhere"),
    Probe("export-ssp --speed -1", 2, "simulation.speed_kmh"),
    Probe("presets extra", 2, "extra"),
    # names that become paths, numbers beyond any float, TOML after a value (issue: reliability, round 2)
    Probe("run " + M + " --set preset.name=../../escaped", 2, "preset.name"),
    Probe("run " + M + " --set preset.name=/etc/passwd", 2, "preset.name"),
    Probe("run " + M + " --set preset.name=.hidden", 2, "preset.name"),
    Probe("run " + M + " --set preset.name=", 2, "preset.name"),
    Probe("run " + M + " --set preset.name=" + "n" * 120, 2, "preset.name"),
    Probe("run " + M + " --set catenary.line.n_spans=1" + "0" * 400, 2, "401 digits"),
    Probe("run " + M + " --set catenary.contact_wire.tension=-1" + "0" * 400, 2, "401 digits"),
    Probe("run " + M + " --set 'catenary.contact_wire.tension=20000\nsimulation.speed_kmh = 100'", 2,
          "one value only"),
    Probe("run " + M + " --set 'preset.name=a\nb'", 2, "one value only"),
    Probe("run " + M + " --out {dir}/" + "x" * 300, 2, "at most 255"),
    Probe("run " + M + " --out {dir}/" + "abc/" * 1100, 2, "at most 4095"),
    Probe("export-ssp --preset {case} --out {dir}/" + "y" * 300 + ".ssp", 2, "at most 255"),
    Probe("run " + M + " --out {dir}/small/res", 2, "free some space"),
    Probe("run " + M + " --out {dir}/limited --quiet", 1, "File too large", file_limit=200_000),
    Probe("report {dir}/truncated-npz", 2, "cannot be read"),
    Probe("compare {dir}/truncated-npz {dir}/results-ok --out {dir}/cmp", 2, "cannot be read"),
    Probe("run --preset {case} --build-dir {dir}/broken-fmus --out {dir}/never", 1, "cannot be read as an FMU"),
    Probe("run --preset {case} --build-dir {dir}/no-resources --out {dir}/never", 1, "no FMU resources"),
    Probe("export-container --preset {case} --out {dir}/afile", 2, "must end in .fmu"),
    Probe("export-container --preset {case} --out {dir}/mine.fmu", 2, "not a container FMU"),
    Probe("run --hold-force", 2, "--hold-force"),
    Probe("build-fmus --speed -5", 2, "simulation.speed_kmh"),
    Probe("run --preset /dev/zero", 2, "/dev/zero"),
    Probe("run --set train.roof_motion=/dev/zero", 2, "train.roof_motion"),
    Probe("run --section nan:inf", 2, "--section"),
    Probe("run --spacing inf --pantographs 2", 2, "train.spacing"),
    # signals: Ctrl-C (130) and SIGTERM (143) as the FMUs are extracted and mid-run
    Probe("run --preset {long} --out {dir}/sig1 --build-dir {dir}/fmus", 130, "interrupted", signal=2),
    Probe("run --preset {long} --out {dir}/sig2 --build-dir {dir}/fmus", 130, "interrupted", signal=2, delay=1.0),
    Probe("run --preset {long} --out {dir}/sig3 --build-dir {dir}/fmus", 143, "terminated", signal=15),
    Probe("run --preset {long} --out {dir}/sig4 --build-dir {dir}/fmus", 143, "terminated", signal=15, delay=1.0),
    # valid runs near the edges
    Probe("run --monolithic --preset en50318-2002 --speed 350 --out {dir}/edge-350", 0),
    Probe("run --monolithic --preset en50318-2002 --speed 333 --out {dir}/edge-333", 0),
    Probe("run --preset {case} --out {dir}/warn --speed 600 --duration 0.9 --set simulation.start_position=10", 0,
          "wave speed"),
]


@dataclass(frozen=True)
class FmuProbe:
    name: str
    code: str                  # run with ``fmu`` an FmuInstance of ``unit`` (set up by the code itself)
    unit: str = "PantocatCatenary"
    expected: str = "fmi2Discard"


CAT = {"preset": "en50318-2002", "overrides": "simulation.start_position = 50.0"}
FMU_PROBES = [
    FmuProbe("unknown preset", "fmu.setup({'preset': 'nope'}, {})", expected="fmi2Error"),
    FmuProbe("unknown override name", "fmu.setup({'overrides': 'catenary.contact_wire.tensoin = 1.0'}, {})",
             expected="fmi2Error"),
    FmuProbe("overrides not TOML", "fmu.setup({'overrides': 'a = = 1'}, {})", expected="fmi2Error"),
    FmuProbe("override out of range", "fmu.setup({'overrides': 'catenary.contact_wire.tension = -1.0'}, {})",
             expected="fmi2Error"),
    FmuProbe("static start with a head given in part", "fmu.setup({'static_start': True, 'head_free_height': 0.2}, "
             "{})", expected="fmi2Error"),
    FmuProbe("static start, the heads from the preset (head parameters 0)",
             f"fmu.setup({{**{CAT!r}, 'static_start': True}}, {{'position': 50.0}}); fmu.do_step(0.0, 5e-4)",
             expected="OK"),
    FmuProbe("monitor span 0", "fmu.setup({'monitor_span': 0}, {})", expected="fmi2Error"),
    FmuProbe("contact force -500 N", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.set(contact_force=-500.0); "
             "fmu.do_step(0.0, 5e-4)"),
    FmuProbe("contact force 1e300 N", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.set(contact_force=1e300); "
             "fmu.do_step(0.0, 5e-4)"),
    FmuProbe("contact force NaN", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.set(contact_force=float('nan')); "
             "fmu.do_step(0.0, 5e-4)", expected="fmi2Error"),
    FmuProbe("position jump", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.set(position=80.0); "
             "fmu.do_step(0.0, 5e-4)"),
    FmuProbe("position off the line", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.set(position=1e4); "
             "fmu.do_step(0.0, 5e-4)"),
    FmuProbe("communication point jump 0 -> 3 s", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.do_step(3.0, 5e-4)"),
    FmuProbe("step not a multiple of the time step", f"fmu.setup({CAT!r}, {{'position': 50.0}}); "
             "fmu.do_step(0.0, 7e-4)", expected="fmi2Error"),
    FmuProbe("contact force on an unused port (one pantograph) after initialization",
             f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.set(contact_force_2=100.0)", expected="fmi2Error"),
    FmuProbe("position on an unused port set during initialization",
             f"fmu.setup({CAT!r}, {{'position': 50.0, 'position_2': 30.0}})", expected="fmi2Error"),
    FmuProbe("0 (the start value) on every unused port", f"fmu.setup({CAT!r}, {{'position': 50.0}}); "
             "fmu.set(position_2=0.0, contact_force_2=0.0, position_4=0.0, contact_force=100.0); "
             "fmu.do_step(0.0, 5e-4)", expected="OK"),
    FmuProbe("experiment starting at 10 s, steps from 10 s",
             "fmu.call('setupExperiment', fmu.slave.setupExperiment, None, 10.0)\n"
             "fmu.call('enterInitializationMode', fmu.slave.enterInitializationMode)\n"
             f"fmu.set(**{CAT!r}, position=50.0)\n"
             "fmu.call('exitInitializationMode', fmu.slave.exitInitializationMode)\n"
             "for n in range(3):\n    fmu.set(contact_force=100.0); fmu.do_step(10.0 + n * 5e-4, 5e-4)",
             expected="OK"),
    FmuProbe("start time NaN", "fmu.call('setupExperiment', fmu.slave.setupExperiment, None, float('nan'))",
             expected="fmi2Error"),
    FmuProbe("numba cannot be imported (exitInitializationMode's status, the message)",
             "assert 'numba' not in sys.modules\nsys.modules['numba'] = None\n"
             "fmu.call('setupExperiment', fmu.slave.setupExperiment, None, 0.0)\n"
             "fmu.call('enterInitializationMode', fmu.slave.enterInitializationMode)\n"
             f"fmu.set(**{CAT!r}, position=50.0)\n"
             "status = fmu.slave.fmi2ExitInitializationMode(fmu.slave.component)\n"
             "assert status == 0, f'exitInitializationMode returned {status}'\n"
             "assert any(m.startswith('[0]') and 'numpy step' in m for m in fmu.messages), fmu.messages\n"
             "fmu.set(contact_force=100.0); fmu.do_step(0.0, 5e-4)", expected="OK"),
    FmuProbe("a second extraction after the first is freed and its folder removed",
             "import os\nother = FmuInstance(sys.argv[1], 'second').__enter__()\nfmu.close()\n"
             "assert not os.path.exists(fmu._dir)\n"
             f"other.setup({CAT!r}, {{'position': 50.0}}); other.set(contact_force=100.0); "
             "other.do_step(0.0, 5e-4); other.close()", expected="OK"),
    FmuProbe("a non-Python host (fmusim) with PANTOCAT_PYTHON naming no file",
             "import os, subprocess\nfrom tests.hosts import locate_fmusim\nexe = locate_fmusim()\n"
             "if isinstance(exe, str):\n    sys.exit(f'no fmusim here: {exe}')\n"
             "env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}\n"
             "env['PANTOCAT_PYTHON'] = '/nowhere/bin/python'\n"
             "proc = subprocess.run([str(exe), '--interface-type', 'cs', '--stop-time', '0.01', sys.argv[1]], "
             "capture_output=True, text=True, env=env, timeout=120)\n"
             "said = [line for line in (proc.stdout + proc.stderr).splitlines() if 'PANTOCAT_PYTHON = ' in line]\n"
             "if proc.returncode != 0 and said:\n    raise RuntimeError('fmi2Instantiate failed: ' + said[0])",
             expected="refused"),
    FmuProbe("doStep after terminate", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.slave.terminate(); "
             "fmu._terminated = True; fmu.do_step(0.0, 5e-4)", expected="fmi2Error"),
    FmuProbe("negative step size", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.do_step(0.0, -5e-4)",
             expected="fmi2Error"),
    FmuProbe("unknown value reference, four times", f"fmu.setup({CAT!r}, {{'position': 50.0}})\n"
             "for _ in range(3):\n    try:\n        fmu.call('getReal', fmu.slave.getReal, [99999])\n"
             "    except FmuError:\n        pass\nfmu.call('getReal', fmu.slave.getReal, [99999])",
             expected="fmi2Error"),
    FmuProbe("fixed parameter set after initialization", f"fmu.setup({CAT!r}, {{'position': 50.0}}); "
             "fmu.set(preset='seed-350')", expected="fmi2Error"),
    FmuProbe("setFMUstate with a garbage pointer", f"fmu.setup({CAT!r}, {{'position': 50.0}}); import ctypes; "
             "fmu.set_state(ctypes.c_void_p(123456))", expected="fmi2Error"),
    FmuProbe("terminate that cannot write its fields", f"fmu.setup({{**{CAT!r}, 'results_folder': '/proc/x/f'}}, "
             "{'position': 50.0}); fmu.do_step(0.0, 5e-4); fmu._terminated = True; "
             "fmu.call('terminate', fmu.slave.terminate)", expected="fmi2Error"),
    FmuProbe("wrong GUID", "from fmpy.fmi2 import FMU2Slave; FMU2Slave(guid='{0-0}', unzipDirectory=fmu._dir, "
             "modelIdentifier='PantocatCatenary', instanceName='g').instantiate()", expected="refused"),
    FmuProbe("NULL logger, unknown preset", "from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, "
             "fmi2CallbackLoggerTYPE, defaultCallbacks\ncb = fmi2CallbackFunctions()\n"
             "cb.logger = fmi2CallbackLoggerTYPE()\ncb.allocateMemory = defaultCallbacks.allocateMemory\n"
             "cb.freeMemory = defaultCallbacks.freeMemory\n"
             "s = FMU2Slave(guid=fmu.md.guid, unzipDirectory=fmu._dir, modelIdentifier='PantocatCatenary', "
             "instanceName='n')\ns.instantiate(callbacks=cb)\ns.setupExperiment(startTime=0.0)\n"
             "s.enterInitializationMode()\ns.setString([fmu.vr['preset']], ['nope'])\n"
             "fmu.call('exitInitializationMode', s.exitInitializationMode)", expected="fmi2Error"),
    FmuProbe("extracted under a folder named 'Müller ü #%'", "import tempfile, os; from fmpy import extract\n"
             "d = extract(sys.argv[1], unzipdir=os.path.join(tempfile.mkdtemp(), 'Müller ü #%'))\n"
             f"with FmuInstance(sys.argv[1], 'm', unzip_dir=d) as other:\n    other.setup({CAT!r}, "
             "{'position': 50.0})\n    other.set(contact_force=100.0)\n    other.do_step(0.0, 5e-4)",
             expected="OK"),
    FmuProbe("garbage FMU state", f"fmu.setup({CAT!r}, {{'position': 50.0}}); "
             "fmu.call('deSerializeFMUstate', fmu.slave.deSerializeFMUstate, b'garbage' * 10)",
             expected="fmi2Error"),
    FmuProbe("valid steps", f"fmu.setup({CAT!r}, {{'position': 50.0}}); fmu.set(contact_force=100.0); "
             "fmu.do_step(0.0, 5e-4)", expected="OK"),
    FmuProbe("pantograph: bad mass list", "fmu.setup({'overrides': 'pantograph.masses = [7.2, -1.0, 5.8]'}, {})",
             unit="PantocatPantograph", expected="fmi2Error"),
    FmuProbe("pantograph: negative compliance", "fmu.setup({}, {}); fmu.set(wire_compliance=-1.0); "
             "fmu.do_step(0.0, 1e-3)", unit="PantocatPantograph"),
    FmuProbe("pantograph: NaN wire height", "fmu.setup({}, {}); fmu.set(wire_height=float('nan')); "
             "fmu.do_step(0.0, 1e-3)", unit="PantocatPantograph", expected="fmi2Error"),
    FmuProbe("vehicle: NaN speed", "fmu.setup({'speed': float('nan')}, {}); fmu.do_step(0.0, 1e-3)",
             unit="PantocatVehicle", expected="fmi2Error"),
    FmuProbe("vehicle: start position -1e6 m", "fmu.setup({'start_position': -1e6}, {})", unit="PantocatVehicle",
             expected="fmi2Error"),
    FmuProbe("vehicle: speed -100 m/s", "fmu.setup({'speed': -100.0}, {})", unit="PantocatVehicle",
             expected="fmi2Error"),
    FmuProbe("vehicle: offset_2 -5 m", "fmu.setup({'pantographs': 2, 'offset_2': -5.0}, {})", unit="PantocatVehicle",
             expected="fmi2Error"),
    FmuProbe("vehicle: experiment starting at 10 s", "fmu.call('setupExperiment', fmu.slave.setupExperiment, None, "
             "10.0); fmu.call('enterInitializationMode', fmu.slave.enterInitializationMode); "
             "fmu.set(start_position=100.0, speed=10.0); "
             "fmu.call('exitInitializationMode', fmu.slave.exitInitializationMode); fmu.do_step(10.0, 1.0); "
             "assert fmu.get_reals(['position']) == [110.0], fmu.get_reals(['position'])",
             unit="PantocatVehicle", expected="OK"),
]

FMU_DRIVER = """
import sys
from master.errors import FmiStatus, FmuError
from master.fmu import FmuInstance
with FmuInstance(sys.argv[1], "probe") as fmu:
    try:
        exec(sys.argv[2])
        print("OK")
    except FmuError as err:
        if "refused its parameters" in str(err):   # the host saw a logged error; the call returned OK
            print(f"fmi2OK, the error only logged: {err}"[:160])
        else:
            name = FmiStatus(err.status).name.capitalize() if err.status is not None else "error"
            print(f"fmi2{name}: {err}"[:160])
    except Exception as err:                       # fmpy's own refusal (e.g. instantiation failed)
        print(f"refused: {err}"[:160])
"""


def run_fmu_probe(probe: FmuProbe, build: Path) -> dict[str, Any]:
    env = {"PYTHONPATH": str(ROOT), "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    proc = subprocess.run([sys.executable, "-c", FMU_DRIVER, str(build / f"{probe.unit}.fmu"), probe.code],
                          capture_output=True, text=True, timeout=300, env=env)
    lines = proc.stdout.strip().splitlines()
    observed = lines[-1] if proc.returncode == 0 and lines else f"crash (exit {proc.returncode})"
    ok = observed.split(":")[0].split(",")[0] == probe.expected and not observed.startswith("fmi2OK, ")
    return {"input": f"{probe.unit}: {probe.name}", "expected": probe.expected, "observed": observed, "ok": ok}


def _setup(folder: Path) -> dict[str, str]:
    import zipfile

    from master.fmu import build_fmus
    from master.run import SolverOptions, run_case
    from tests.helpers import short_line
    (folder / "tmp").mkdir()
    (folder / "afile").write_text("mine")
    (folder / "mine.fmu").write_text("my own file")
    (folder / "mydata").mkdir()
    (folder / "mydata" / "notes.txt").write_text("mine too")
    (folder / "emptydir").mkdir()
    case = folder / "case.toml"
    case.write_text(short_line(**SHORT_CASE).to_toml())
    long = folder / "long.toml"
    long.write_text(short_line(spans=10, **{**SHORT_CASE, "simulation.duration": 5.0}).to_toml())
    (folder / "latin1.toml").write_bytes("name = 'M\xfcller'".encode("latin-1"))
    (folder / "bad.toml").write_text("[catenary\n")
    (folder / "unknown-key.toml").write_text(case.read_text() + "\n[extra]\nfoo = 1\n")
    run_case(short_line(**SHORT_CASE), options=SolverOptions(monolithic=True), out=folder / "results-ok")
    run_case(short_line(**SHORT_CASE), options=SolverOptions(monolithic=True), out=folder / "truncated")
    summary = folder / "truncated" / "summary.json"
    summary.write_text(summary.read_text()[:100])
    run_case(short_line(**SHORT_CASE), options=SolverOptions(monolithic=True), out=folder / "truncated-npz")
    npz = folder / "truncated-npz" / "timeseries.npz"
    npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 3])
    build_fmus(folder / "fmus")
    for name, damage in (("broken-fmus", "truncated"), ("no-resources", "resources")):
        shutil.copytree(folder / "fmus", folder / name)
        fmu = folder / name / "PantocatCatenary.fmu"
        if damage == "truncated":
            fmu.write_bytes(fmu.read_bytes()[:1000])
        else:
            with zipfile.ZipFile(fmu) as z:
                items = {i.filename: z.read(i.filename) for i in z.infolist()
                         if not i.filename.startswith("resources/")}
            with zipfile.ZipFile(fmu, "w") as z:
                for member, data in items.items():
                    z.writestr(member, data)
        for p in (folder / name).iterdir():          # newer than the sources: not rebuilt
            os.utime(p)
    small = folder / "small"                          # a file system with 300 kB free (root only: else 0 bytes)
    small.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(small)], capture_output=True).returncode:
        small.chmod(0o555)                            # no tmpfs here: a folder that cannot be written instead
    return {"dir": str(folder), "case": str(case), "long": str(long)}


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in [folder / "afile", folder / "mine.fmu", folder / "mydata" / "notes.txt"]}


def _leftovers(folder: Path) -> list[str]:
    """What an interrupted or failed run may have left: temporary and partial folders."""
    tmp = folder / "tmp"
    return sorted([p.name for p in tmp.iterdir()] + [p.name for p in folder.iterdir()
                                                   if p.name.startswith(".") and not p.name.startswith(".ok")])


def _signalled(cmd: list[str], probe: Probe, folder: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    """Run ``cmd``, and send ``probe.signal`` once its FMUs are being extracted (+ ``probe.delay``)."""
    import time
    proc = subprocess.Popen(cmd, cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 120
    tmp = folder / "tmp"
    while not any(p.name.startswith("pantocat-fmu-") for p in tmp.iterdir()) and proc.poll() is None:
        if time.monotonic() > deadline:
            break
        time.sleep(0.01)
    time.sleep(probe.delay)
    if proc.poll() is None:
        proc.send_signal(probe.signal)
    out, err = proc.communicate(timeout=300)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def run_probe(probe: Probe, names: dict[str, str], folder: Path) -> dict[str, Any]:
    args = shlex.split(probe.args.format(**names))          # "\n" in a probe: a real newline in the value
    before = _snapshot(folder)
    left_before = _leftovers(folder)
    env = {"PYTHONPATH": str(ROOT), "PATH": os.environ.get("PATH", "/usr/bin:/bin"), "TMPDIR": str(folder / "tmp")}
    quiet = ["--quiet"] if args[:1] == ["run"] and not (probe.status == 0 and probe.needle) and not probe.signal else []
    cmd = [sys.executable, "-m", "master", *args, *quiet]
    if probe.signal:
        proc = _signalled(cmd, probe, folder, env)
    else:
        limit = None
        if probe.file_limit:
            def limit() -> None:
                import resource
                resource.setrlimit(resource.RLIMIT_FSIZE, (probe.file_limit, probe.file_limit))
        proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=600, env=env,
                              preexec_fn=limit)
    lines = proc.stderr.strip().splitlines()
    traceback = "Traceback" in proc.stderr
    needle_ok = not probe.needle or probe.needle in proc.stderr
    one_line = probe.status == 0 or len(lines) == 1
    kept = _snapshot(folder) == before
    clean = _leftovers(folder) == left_before
    ok = proc.returncode == probe.status and needle_ok and one_line and not traceback and kept and clean
    observed = f"exit {proc.returncode}" + (f": {lines[-1][:110]}" if lines else "")
    if traceback:
        observed += " (traceback)"
    if not kept:
        observed += " (a user's file changed)"
    if not clean:
        observed += f" (left {sorted(set(_leftovers(folder)) - set(left_before))})"
    shown = probe.args.format(dir="DIR", case="case.toml", long="long.toml").replace("\n", "\\n")
    if len(shown) > 120:
        shown = shown[:100] + f"… ({len(shown)} characters)"
    if probe.signal:
        shown += f" + {'SIGINT' if probe.signal == 2 else 'SIGTERM'}" + (f" after {probe.delay:g} s" if probe.delay
                                                                            else " at the FMUs' extraction")
    if probe.file_limit:
        shown += f" (files limited to {probe.file_limit // 1000} kB)"
    return {"input": shown, "expected": f"exit {probe.status}" + (f", '{probe.needle}'" if probe.needle else ""),
            "observed": observed, "ok": ok}


def _print_table(rows: list[dict[str, Any]], first: str, second: str, *, code: bool) -> None:
    print(f"| {first} | {second} | observed | |")
    print("|---|---|---|---|")
    for r in rows:
        name = f"`{r['input']}`" if code else r["input"]
        print(f"| {name} | {r['expected']} | {r['observed'].replace('|', '/')} | {'ok' if r['ok'] else '**no**'} |")


def main() -> int:
    ap = parser(__doc__)
    ap.add_argument("--fmu-only", action="store_true", help="run the FMU probes only (not the command-line inputs)")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="pantocat-probe-") as tmp:
        folder = Path(tmp)
        if not args.fmu_only:
            names = _setup(folder)          # the FMUs are built there too
            for probe in PROBES:
                rows.append(run_probe(probe, names, folder))
                print(("ok  " if rows[-1]["ok"] else "FAIL") + f" {rows[-1]['input']}: {rows[-1]['observed']}",
                      file=sys.stderr, flush=True)
            subprocess.run(["umount", str(folder / "small")], capture_output=True)
        from master.fmu import build_fmus
        build = folder / "fmus"
        build_fmus(build)
        fmu_rows = []
        for probe in FMU_PROBES:
            fmu_rows.append(run_fmu_probe(probe, build))
            r = fmu_rows[-1]
            print(("ok  " if r["ok"] else "FAIL") + f" {r['input']}: {r['observed']}", file=sys.stderr, flush=True)
    n_ok = sum(r["ok"] for r in rows)
    if not args.fmu_only:
        print(f"{n_ok} of {len(rows)} command-line inputs handled as expected\n")
        _print_table(rows, "input (`python -m master …`)", "expected", code=True)
    n_fmu = sum(r["ok"] for r in fmu_rows)
    print(f"\n{n_fmu} of {len(fmu_rows)} FMU probes (through fmpy) answered with the expected status\n")
    _print_table(fmu_rows, "FMU probe", "expected status", code=False)
    if args.json:
        write_json(args.json, module_name(__file__), {"rows": rows, "fmu_rows": fmu_rows, "passed": n_ok + n_fmu,
                                                      "total": len(rows) + len(fmu_rows)})
    return 0 if n_ok == len(rows) and n_fmu == len(fmu_rows) else 1


if __name__ == "__main__":
    sys.exit(main())
