"""One co-simulation run through the FMUs, turned into a :class:`models.monolithic.RunResult`."""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from master.cosim import FmuCatenary, FmuPantograph, Vehicle, cosimulate
from master.fmu import DEFAULT_BUILD_DIR, FmuInstance, build_fmus
from models.monolithic import RunResult
from models.params import ParameterError
from models.presets import Preset


def check_exchange_period(preset: Preset, exchange_period: float | None) -> float:
    dt = preset.simulation.time_step
    h = dt if exchange_period is None else float(exchange_period)
    k = round(h / dt)
    if not h > 0 or k < 1 or abs(k * dt - h) > 1e-9 * h:
        raise ParameterError("exchange_period", exchange_period,
                             f"must be a whole multiple of the time step {dt} s")
    return h


def run_fmus(preset: Preset, exchange_period: float | None = None, coupling: str = "gauss-seidel",
             iterations: int = 0, explicit: bool = False, build_dir: Path = DEFAULT_BUILD_DIR,
             fields_dir: Path | None = None, progress: Callable[[int, int], None] | None = None,
             unzip_dirs: dict[str, str] | None = None) -> RunResult:
    """Build the FMUs if needed, co-simulate ``preset`` and collect the results.

    The catenary FMU writes every internal step's dropper forces and support quantities to
    ``fields_dir`` (a temporary folder unless given); the result holds them at the communication
    points. ``unzip_dirs`` maps FMU names to folders where they are already extracted (see
    :class:`master.fmu.FmuInstance`)."""
    h = check_exchange_period(preset, exchange_period)
    if unzip_dirs is None:
        paths = build_fmus(build_dir)
    else:                           # already built and extracted by the caller
        paths = {name: Path(build_dir) / f"{name}.fmu" for name in unzip_dirs}
    sim = preset.simulation
    own_dir = fields_dir is None
    folder = Path(tempfile.mkdtemp(prefix="pantocat-fields-")) if own_dir else Path(fields_dir)
    toml = Path(tempfile.mkdtemp(prefix="pantocat-preset-")) / "preset.toml"
    toml.write_text(preset.to_toml(), encoding="utf-8")
    try:
        dirs = unzip_dirs or {}
        with FmuInstance(paths["PantocatCatenary"], "catenary", dirs.get("PantocatCatenary")) as cat_fmu, \
                FmuInstance(paths["PantocatPantograph"], "pantograph", dirs.get("PantocatPantograph")) as pan_fmu:
            catenary = FmuCatenary(cat_fmu, {"preset": str(toml), "dropper_model": sim.dropper_model,
                                             "results_folder": str(folder)})
            pantograph = FmuPantograph(pan_fmu, {"preset": str(toml)})
            co = cosimulate(catenary, pantograph, Vehicle(sim.start_position, sim.speed), preset.duration, h,
                            coupling, iterations, explicit, progress)
        fields = dict(np.load(folder / "catenary_fields.npz"))
    finally:
        shutil.rmtree(toml.parent, ignore_errors=True)
        if own_dir:
            shutil.rmtree(folder, ignore_errors=True)
    # communication points kept: all, or every output_step (a whole number of exchanges)
    stride = 1 if sim.output_step is None else max(1, int(round(sim.output_step / h)))
    keep = np.arange(0, co.time.size, stride)
    pick = keep * int(round(h / sim.time_step))          # the matching internal steps of the fields
    return RunResult(
        preset=preset, dropper_model=sim.dropper_model, time=co.time[keep], position=co.position[keep],
        contact_force=co.contact_force[keep], head_height=co.head_height[keep], wire_height=co.wire_height[keep],
        dropper_force=fields["dropper_force"][pick], support_uplift=fields["support_uplift"][pick],
        support_force=fields["support_force"][pick], slack_droppers=fields["slack_droppers"][pick],
        pantograph=co.head_height[keep, None], dropper_x=fields["dropper_x"], dropper_span=fields["dropper_span"],
        dropper_index=fields["dropper_index"], dropper_static_force=fields["dropper_static_force"],
        support_x=fields["support_x"], wall_time=co.wall_time,
        info={"solver": "co-simulation", "coupling": coupling, "exchange_period": h, "iterations": iterations})
