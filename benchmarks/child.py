"""One timed run in a fresh process, printed as one JSON line: the unit of the harness and of
``ab_compare``'s monolithic mode.

    python -m benchmarks.child --mode monolithic --dropper rod [--spans 20] [--duration 2] [--pantographs 2]

Prints ``{"wall": ..., "build": ..., "run": ..., "loop": ..., "simulated": ..., "rss_mb": ...}``:
wall = solver import, model build and run (the imports of numpy and the presets not counted),
build = constructing the solver, run = ``run()`` alone, loop = the run's own wall time (the
result's ``wall_time``), simulated = simulated time, s; rss_mb = the process's peak memory;
solver = the module of the monolithic solver that ran.

This module imports only the standard library, ``models`` and ``master``, so that
``ab_compare`` can run it by its file path against another tree on ``PYTHONPATH``; the monolithic
mode accepts both solver APIs (``models.coupling.monolithic`` and, in revisions before it,
``models.monolithic``).
"""
from __future__ import annotations

import argparse
import importlib
import json
import resource
import time
from pathlib import Path
from typing import Any


def monolithic_solver(preset: Any, dropper: str) -> Any:
    """The monolithic solver of ``preset`` with ``dropper`` droppers, in whichever API the tree has."""
    try:
        module = importlib.import_module("models.coupling.monolithic")
    except ModuleNotFoundError:          # revisions before models/coupling/ (e.g. 69c5f97)
        module = importlib.import_module("models.monolithic")
        return module.MonolithicSolver(preset, dropper)
    return module.MonolithicSolver(preset.with_dropper_model(dropper))


def measure(mode: str, dropper: str, preset_name: str = "seed-350", *, spans: int | None = None,
            duration: float | None = None, time_step: float | None = None,
            build_dir: Path | None = None, pantographs: int | None = None) -> dict[str, Any]:
    """Run one case and return its timings (see the module's docstring)."""
    from models.presets import load_preset
    preset = load_preset(preset_name)
    changes: dict[str, Any] = {}
    if spans:
        changes["catenary.line.n_spans"] = spans
    if duration:
        changes["simulation.duration"] = duration
    if time_step:
        changes["simulation.time_step"] = time_step
    if pantographs:
        changes["train.pantographs"] = pantographs
    preset = preset.replace(**changes)
    out: dict[str, Any] = {"mode": mode, "dropper": dropper, "preset": preset_name}
    t0 = time.perf_counter()
    if mode == "monolithic":
        solver = monolithic_solver(preset, dropper)
        t1 = time.perf_counter()
        result = solver.run()
        t2 = time.perf_counter()
        out.update(build=t1 - t0, run=t2 - t1, n_dof=int(solver.catenary.n_dof), n_steps=int(solver.n_steps),
                   solver=type(solver).__module__)
    else:
        from master.fmu import DEFAULT_BUILD_DIR
        from master.run import run_fmus
        result = run_fmus(preset.with_dropper_model(dropper), build_dir=build_dir or DEFAULT_BUILD_DIR)
        t2 = time.perf_counter()
    out.update(wall=t2 - t0, loop=float(result.wall_time), simulated=float(result.simulated_time),
               rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--mode", choices=("monolithic", "fmu"), default="monolithic")
    ap.add_argument("--dropper", default="rod")
    ap.add_argument("--preset", default="seed-350")
    ap.add_argument("--spans", type=int, help="number of spans (default: the preset's)")
    ap.add_argument("--duration", type=float, help="simulated time, s (default: the preset's)")
    ap.add_argument("--time-step", type=float, help="time step, s (default: the preset's)")
    ap.add_argument("--build-dir", type=Path, help="FMU build folder (fmu mode; default: build/fmus)")
    ap.add_argument("--pantographs", type=int, help="raised pantographs (default: the preset's train)")
    args = ap.parse_args()
    print(json.dumps(measure(args.mode, args.dropper, args.preset, spans=args.spans, duration=args.duration,
                             time_step=args.time_step, build_dir=args.build_dir, pantographs=args.pantographs)))


if __name__ == "__main__":
    main()
