"""Small models and runs shared by the tests."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from models.presets import Preset, load_preset

ROOT = Path(__file__).resolve().parents[1]

#: a short co-simulation case on the short line: 0.6 s at 300 km/h from the second support
CASE = {"simulation.speed_kmh": 300.0, "simulation.start_position": 60.0, "simulation.duration": 0.6,
        "pantograph.static_uplift": 200.0}


def short_line(spans: int = 4, element_length: float = 1.0, **changes: Any) -> Preset:
    """The EN 50318 reference catenary cut to a few spans, with a coarse mesh: fast to build."""
    preset = load_preset("en50318-2002").replace(**{
        "catenary.line.n_spans": spans,
        "catenary.line.element_length": element_length,
    })
    return preset.replace(**changes) if changes else preset


def run_direct(preset: Preset, **options: Any) -> np.ndarray:
    """The contact force of a co-simulation of ``preset`` with the in-process slaves; ``options`` of
    :class:`master.cosim.CouplingOptions` (``h`` for the exchange period, default the time step)."""
    return run_direct_all(preset, **options)[:, 0]


def run_direct_all(preset: Preset, **options: Any) -> np.ndarray:
    """Every pantograph's contact force (nt, p) of :func:`run_direct`."""
    from master.cosim import CouplingOptions, Vehicle, cosimulate, direct_ports
    cat, pans = direct_ports(preset)
    sim = preset.simulation
    opts = CouplingOptions(exchange_period=options.pop("h", sim.time_step), **options)
    return cosimulate(cat, pans, Vehicle.of(preset), duration=preset.duration, options=opts).contact_forces
