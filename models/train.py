"""The train under the line: how many pantographs are raised, how far apart, which pantograph each
is, and the vertical motion of the car roof under each (a recorded CSV); :class:`Vehicle` moves
them (for the co-simulation master and the monolithic solver alike).

The leading pantograph runs at ``simulation.start_position`` and is the preset's ``[pantograph]``;
the trailing ones follow at the offsets the spacing gives, each the leading one's table repeated
or its own ``[[train.trailing]]`` table (mixed pantographs). A trailing pantograph whose position
is not yet on the line (negative) presses on the rigid wire of the line's start and loads nothing;
it enters the line as the train runs on.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from models.interface import BaseMotion
from models.pantograph.params import PantographParams
from models.params import ParameterError, check_plausible
from models.tables import csv_text, read_table

if TYPE_CHECKING:
    from models.presets import Preset

#: the most pantographs a train takes (the catenary FMU has four contact ports)
MAX_PANTOGRAPHS = 4
#: the plausible gap between consecutive pantographs, m (``spacing``; the vehicle FMU's offsets too)
MIN_SPACING, MAX_SPACING = 1.0, 5000.0


@dataclass(frozen=True)
class TrainParams:
    """pantographs: number of raised pantographs (1–4); spacing: m between consecutive pantographs,
    one value for all or one per gap (leading to trailing); trailing: one pantograph table per
    trailing pantograph (none: the ``[pantograph]`` table repeated); roof_motion: path of a CSV of
    car-roof vertical displacement (``time_s`` and one ``displacement_m`` column for every
    pantograph, or one for all; None: no roof motion), read by the vehicle (the master's, the
    monolithic solver's, the vehicle FMU's) and checked before a run (:func:`load_roof_motion`)."""

    pantographs: int = 1
    spacing: float | tuple[float, ...] = 200.0
    trailing: tuple[PantographParams, ...] = ()
    roof_motion: str | None = None

    def __post_init__(self) -> None:
        n = self.pantographs
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_PANTOGRAPHS:
            raise ParameterError("pantographs", n, f"must be an integer from 1 to {MAX_PANTOGRAPHS}")
        gaps = self.gaps
        if isinstance(self.spacing, tuple) and n > 1 and len(self.spacing) != n - 1:     # one pantograph: unused
            raise ParameterError("spacing", list(self.spacing), f"needs {n - 1} values, one per gap between "
                                 f"{n} pantographs (or one value for all)")
        if not isinstance(self.spacing, tuple):
            check_plausible("spacing", self.spacing, MIN_SPACING, MAX_SPACING, "m")
        for i, gap in enumerate(gaps):
            check_plausible(f"spacing[{i}]", gap, MIN_SPACING, MAX_SPACING, "m")
        if self.trailing and n > 1 and len(self.trailing) != n - 1:
            raise ParameterError("trailing", f"{len(self.trailing)} tables",
                                 f"needs {n - 1} pantograph tables, one per trailing pantograph (or none)")
        if self.roof_motion is not None and not self.roof_motion.strip():
            raise ParameterError("roof_motion", self.roof_motion, "give a CSV file's path, or leave it out")

    @property
    def gaps(self) -> tuple[float, ...]:
        """The distance between consecutive pantographs, m (leading to trailing)."""
        n = self.pantographs
        if isinstance(self.spacing, tuple):
            return tuple(float(s) for s in self.spacing)[:n - 1]
        return (float(self.spacing),) * (n - 1)

    @property
    def offsets(self) -> tuple[float, ...]:
        """Each pantograph's distance behind the leading one, m (0 first)."""
        out = [0.0]
        for gap in self.gaps[: self.pantographs - 1]:
            out.append(out[-1] + gap)
        return tuple(out)

    def pantograph(self, index: int, leading: PantographParams) -> PantographParams:
        """Pantograph ``index`` (0 = the leading one, whose table is ``leading``)."""
        if not 0 <= index < self.pantographs:
            raise ParameterError("pantograph index", index + 1, f"the train has {self.pantographs} pantographs")
        if index == 0 or not self.trailing:
            return leading
        return self.trailing[index - 1]


def train_changes(pantographs: int | None, spacing: float | None) -> dict[str, Any]:
    """The preset changes (dotted name -> value) that raise ``pantographs`` at ``spacing`` (m); a
    None keeps the preset's own."""
    changes: dict[str, Any] = {}
    if pantographs is not None:
        changes["train.pantographs"] = pantographs
    if spacing is not None:
        changes["train.spacing"] = spacing
    return changes


@dataclass(frozen=True)
class RoofMotion:
    """Car-roof vertical displacement under each pantograph, sampled at ``time`` (s): ``displacement``
    (nt, pantographs), m, linear between samples and held before the first and after the last."""

    time: np.ndarray
    displacement: np.ndarray

    def base(self, t: float, index: int) -> BaseMotion:
        """Roof displacement and velocity under pantograph ``index`` at time ``t`` (the velocity is the
        slope of the sample interval that begins at or before ``t``; a time within round-off of a
        sample counts as that sample's, so that hosts that add up their step sizes get the same)."""
        tt, z = self.time, self.displacement[:, index]
        snap = 1e-9 * max(1.0, abs(t))
        if t < tt[0] - snap:
            return BaseMotion(float(z[0]), 0.0)
        if t >= tt[-1] - snap:
            return BaseMotion(float(z[-1]), 0.0)
        k = max(0, int(np.searchsorted(tt, t + snap, side="right")) - 1)
        slope = (z[k + 1] - z[k]) / (tt[k + 1] - tt[k])
        return BaseMotion(float(z[k] + slope * (t - tt[k])), float(slope))

    @property
    def end(self) -> float:
        return float(self.time[-1])


def roof_motion_text(source: str) -> str:
    """The CSV text of a roof-motion record: the text itself (several lines) or the file at ``source``."""
    return csv_text("train.roof_motion", source)


def load_roof_motion(source: str, pantographs: int) -> RoofMotion:
    """Read a roof-motion CSV (a path, or the CSV text): a header row, then ``time_s`` and one
    displacement column (m) per pantograph, or one column for all; times increasing."""
    name = "train.roof_motion"
    _, data = read_table(name, source, tuple(sorted({2, pantographs + 1})),
                         f"time_s and 1 or {pantographs} displacement columns (one per pantograph)")
    time, z = data[:, 0], data[:, 1:]
    if np.abs(z).max() > 1.0:
        raise ParameterError(name, float(np.abs(z).max()), "a roof displacement above 1 m is not plausible")
    if z.shape[1] == 1:
        z = np.repeat(z, pantographs, axis=1)
    return RoofMotion(time, z)


NO_BASE_MOTION = BaseMotion(0.0, 0.0)


@dataclass(frozen=True)
class Vehicle:
    """Constant speed (m/s), the leading pantograph from a start position (m), the others at
    ``offsets`` behind it (m, 0 first), and the car-roof motion under each (None: none)."""

    start: float
    speed: float
    offsets: tuple[float, ...] = (0.0,)
    roof: RoofMotion | None = None

    @classmethod
    def of(cls, preset: Preset) -> Vehicle:
        """The vehicle of ``preset``: its speed, start position and train."""
        sim, train = preset.simulation, preset.train
        roof = load_roof_motion(train.roof_motion, train.pantographs) if train.roof_motion is not None else None
        return cls(sim.start_position, sim.speed, preset.offsets, roof)

    @property
    def count(self) -> int:
        return len(self.offsets)

    def position(self, t: float) -> float:
        """The leading pantograph's position at ``t``, m."""
        return self.start + self.speed * t

    def positions(self, t: float) -> list[float]:
        return [self.start - d + self.speed * t for d in self.offsets]

    def base(self, t: float, index: int = 0) -> BaseMotion:
        return NO_BASE_MOTION if self.roof is None else self.roof.base(t, index)
