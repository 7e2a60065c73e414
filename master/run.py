"""One case, run and written: the one path shared by ``run``, ``validate`` and the sweep worker.

:func:`simulate` runs a preset with the solver its :class:`SolverOptions` choose (the monolithic
reference or the FMU co-simulation, :func:`run_fmus`); :func:`run_case` also writes the results
folder and returns the summary.
"""
from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from master.cosim import CouplingOptions, FmuCatenary, FmuPantograph, Progress, Vehicle, cosimulate, fmu_parameters
from master.fmu import DEFAULT_BUILD_DIR, FmuInstance, build_fmus
from master.results import write_results
from models.coupling.record import LineLayout, RunInfo, RunResult
from models.coupling.slaves import FIELDS_FILE
from models.params import ParameterError
from models.presets import Preset
from models.timegrid import whole_multiple

SOLVER_COSIM = "co-simulation (FMUs)"


@dataclass(frozen=True)
class SolverOptions:
    """Which solver runs a case: the monolithic reference solver, or the FMU co-simulation with
    ``coupling`` options, its FMUs built into ``build_dir``."""

    monolithic: bool = False
    coupling: CouplingOptions = field(default_factory=CouplingOptions)
    build_dir: Path = DEFAULT_BUILD_DIR

    def __post_init__(self) -> None:
        if self.monolithic and self.coupling != CouplingOptions():
            raise ParameterError("coupling", self.coupling,
                                 "the exchange period, coupling and iterations apply to the co-simulation, "
                                 "not to the monolithic solver")


def run_fmus(preset: Preset, *, options: CouplingOptions = CouplingOptions(), build_dir: Path = DEFAULT_BUILD_DIR,
             fields_dir: Path | None = None, progress: Progress | None = None,
             unzip_dirs: dict[str, str] | None = None) -> RunResult:
    """Build the FMUs if needed, co-simulate ``preset`` and collect the results.

    The catenary FMU writes every internal step's dropper forces and support quantities to
    ``fields_dir`` (a temporary folder unless given); the result holds them at the communication
    points. ``unzip_dirs`` maps FMU names to folders where they are already extracted (see
    :class:`master.fmu.FmuInstance`)."""
    sim = preset.simulation
    options = options.for_time_step(sim.time_step)
    h = options.exchange_period
    assert h is not None
    if unzip_dirs is None:
        paths = build_fmus(build_dir)
    else:                           # already built and extracted by the caller
        paths = {name: Path(build_dir) / f"{name}.fmu" for name in unzip_dirs}
    own_dir = fields_dir is None
    folder = Path(tempfile.mkdtemp(prefix="pantocat-fields-")) if own_dir else Path(str(fields_dir))
    toml = Path(tempfile.mkdtemp(prefix="pantocat-preset-")) / "preset.toml"
    toml.write_text(preset.to_toml(), encoding="utf-8")
    try:
        dirs = unzip_dirs or {}
        cat_par, pan_par = fmu_parameters(preset, str(toml), results_folder=str(folder))
        with FmuInstance(paths["PantocatCatenary"], "catenary", dirs.get("PantocatCatenary")) as cat_fmu, \
                FmuInstance(paths["PantocatPantograph"], "pantograph", dirs.get("PantocatPantograph")) as pan_fmu:
            co = cosimulate(FmuCatenary(cat_fmu, cat_par), FmuPantograph(pan_fmu, pan_par),
                            Vehicle(sim.start_position, sim.speed), duration=preset.duration, options=options,
                            progress=progress)
        with np.load(folder / FIELDS_FILE) as data:
            fields = {k: data[k] for k in data.files}
    finally:
        shutil.rmtree(toml.parent, ignore_errors=True)
        if own_dir:
            shutil.rmtree(folder, ignore_errors=True)
    # communication points kept: all, or every output_step (a whole number of exchanges)
    stride = 1 if sim.output_step is None else whole_multiple("simulation.output_step", sim.output_step, h,
                                                              "the exchange period")
    keep = np.arange(0, co.time.size, stride)
    pick = keep * whole_multiple("exchange_period", h, sim.time_step)   # the matching internal steps
    rows = {name: fields[name][pick] for name in ("dropper_force", "support_uplift", "support_force",
                                                   "slack_droppers")}
    exchanged = {name: co.rows[name][keep] for name in ("time", "position", "contact_force", "wire_height")}
    info = RunInfo(SOLVER_COSIM, sim.time_step, keep.size - 1, coupling=options.coupling, exchange_period=h,
                   iterations=options.iterations)
    return RunResult.assemble(preset, head_height=co.head_height[keep], catenary_rows=rows,  # type: ignore[arg-type]
                              layout=LineLayout.from_arrays(fields), info=info, wall_time=co.wall_time,
                              exchanged=exchanged)


def simulate(preset: Preset, *, options: SolverOptions, progress: Progress | None = None,
             unzip_dirs: dict[str, str] | None = None) -> RunResult:
    """Run ``preset`` with the solver ``options`` choose."""
    if options.monolithic:
        from models.coupling.monolithic import MonolithicSolver
        return MonolithicSolver(preset).run(progress=progress)
    return run_fmus(preset, options=options.coupling, build_dir=options.build_dir, progress=progress,
                    unzip_dirs=unzip_dirs)


def run_case(preset: Preset, *, options: SolverOptions, out: Path, section: tuple[float, float] | None = None,
             extra_inputs: dict[str, Any] | None = None, progress: Progress | None = None,
             unzip_dirs: dict[str, str] | None = None) -> tuple[RunResult, dict[str, Any]]:
    """Run ``preset`` and write its results folder ``out``; returns the result and the summary.
    ``extra_inputs`` go into summary.json's ``inputs`` block beside the case's own."""
    result = simulate(preset, options=options, progress=progress, unzip_dirs=unzip_dirs)
    return result, write_results(result, out, section=section, extra_inputs=extra_inputs)
