"""One container FMU of the whole coupled system, for tools without SSP (Simulink, Dymola, fmusim,
any FMI 2.0 importer): the case FMUs of the catenary, one pantograph per pantograph of the train
and the vehicle, connected inside one FMU by fmu-manipulation-toolbox's FMU container.

By default the container steps its FMUs in sequence, the pantographs, then the catenary, then the
vehicle, which is the master's Gauss–Seidel ordering (``python -m master run``); ``parallel``
steps them all from the values of the exchange's start, the Jacobi ordering with the forces held
(``run --coupling jacobi --hold-force``). Its outputs are each pantograph's contact force and head
height and the catenary's wire height at it (port k suffixed ``_k``). It carries the case (the
case FMUs need no parameter), its step is the case's time step and its DefaultExperiment the
case's, and only numeric start values are given to the embedded FMUs (the container's own reader
splits strings on spaces)."""
from __future__ import annotations

import logging
import shutil
import tempfile
from pathlib import Path

from master.case_fmus import build_case_fmus, carried_preset, case_parameters, experiment_of
from master.errors import FmuError, UsageError
from master.files import OutputError, check_archive_out
from master.fmu import DEFAULT_BUILD_DIR, UNITS, rewrite_fmu
from master.model_description import set_case
from models import interface
from models.interface import instance_name, port_name
from models.presets import Preset

#: the container's outputs: (component's output, container output of pantograph k)
OUTPUTS = (("pantograph", "contact_force"), ("pantograph", "head_height"), ("catenary", "wire_height"))
_FILES = {unit.name: unit.model_identifier for unit in interface.UNITS}


def check_container_out(out: Path) -> None:
    """Raise OutputError unless ``out`` is a new ``.fmu`` file or a container FMU of ours."""
    out = Path(out)
    if out.suffix != ".fmu":
        raise OutputError("--out", out, "must end in .fmu (the container is an FMU)")
    check_archive_out("--out", out, member="resources/container.txt", kind="container FMU")


def _numbers(values: dict) -> dict[str, str]:
    """The numeric start values, as the container takes them (text)."""
    out = {}
    for name, value in values.items():
        if isinstance(value, bool):
            out[name] = "true" if value else "false"
        elif isinstance(value, (int, float)):
            out[name] = repr(value)
    return out


def export_container(preset: Preset, preset_arg: str, out: Path, *, parallel: bool = False,
                     build_dir: Path = DEFAULT_BUILD_DIR) -> Path:
    """Write the container FMU of ``preset`` (given as ``preset_arg``, then changed) to ``out``."""
    try:
        from fmu_manipulation_toolbox.assembly import AssemblyNode
    except ImportError as err:                                  # a dependency of the package
        raise UsageError(f"export-container needs fmu-manipulation-toolbox ({err}); pip install "
                         "fmu-manipulation-toolbox") from None
    out = Path(out)
    check_container_out(out)
    count = preset.train.pantographs
    carried, ref, overrides = carried_preset(preset, preset_arg)
    params = case_parameters(ref, carried, overrides=overrides)
    with tempfile.TemporaryDirectory(prefix="pantocat-container-") as tmp:
        work = Path(tmp)
        build_case_fmus(carried, preset_arg, work, build_dir)
        node = AssemblyNode(out.name, step_size=preset.simulation.time_step, sequential=not parallel,
                            auto_link=False, auto_input=False, auto_output=False)
        pantographs = [instance_name("pantograph", k) for k in range(count)]
        order = [*pantographs, "catenary", "vehicle"]            # sequential: Gauss-Seidel
        for name in order:
            node.add_fmu(f"{name}.fmu", f"{_FILES[name.split('_')[0]]}.fmu")
        for k, name in enumerate(pantographs):
            if k:                                                # the case FMU's starts are pantograph 1's
                unit = UNITS[_FILES["pantograph"]]
                allowed = set(unit.names("parameter") + unit.names("input"))
                for var, value in _numbers(params[name]).items():
                    if var in allowed:
                        node.add_start_value(f"{name}.fmu", var, value)
        for a, av, b, bv in interface.connections(count):
            node.add_link(f"{a}.fmu", av, f"{b}.fmu", bv)
        for k in range(count):
            for component, var in OUTPUTS:
                source = instance_name("pantograph", k) if component == "pantograph" else "catenary"
                output = var if component == "pantograph" else port_name(var, k)
                node.add_output(f"{source}.fmu", output, port_name(var, k))
        quiet = logging.getLogger("fmu_manipulation_toolbox")
        level = quiet.level
        quiet.setLevel(logging.CRITICAL)      # the loop through the pantographs is the coupling, the speeds
        # and the unused ports are start values: what it would log is by design (it raises on errors)
        try:
            node.make_fmu(work)
        except Exception as err:       # noqa: BLE001 - the toolbox's errors are of several kinds
            raise FmuError(f"fmu-manipulation-toolbox could not build the container: {type(err).__name__}: "
                           f"{err}") from None
        finally:
            quiet.setLevel(level)
        built = work / out.name
        _set_experiment(built, preset)
        out.parent.mkdir(parents=True, exist_ok=True)
        partial = out.with_name(f".{out.name}.partial")
        shutil.copyfile(built, partial)
        partial.replace(out)
    return out


def _set_experiment(fmu: Path, preset: Preset) -> None:
    """The container's DefaultExperiment: the case's step and stop time."""
    rewrite_fmu(fmu, fmu, lambda root, members: set_case(root, {}, experiment_of(preset)))
