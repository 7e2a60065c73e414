"""The co-simulation master: a fixed exchange period, Gauss–Seidel or Jacobi ordering.

It drives two *ports*, a catenary and a pantograph, through a small protocol, so the same loop
steps FMUs through fmpy (:mod:`master.fmu`) and, in tests, the slave classes of
:mod:`models.slaves` directly (:class:`DirectCatenary`, :class:`DirectPantograph`). The built-in
vehicle moves the pantograph at constant speed from its start position, with optional roof motion.

Time is ``n·h`` from an integer counter. Gauss–Seidel: the pantograph steps first with the
catenary's outputs at t_n (its height, velocity and the affine model of its next-step height), then
the catenary steps with the pantograph's force at t_{n+1}. Jacobi: both step from t_n values, the
catenary with the force extrapolated linearly from the last two exchanges. ``iterations > 0``
repeats each exchange with the newest values after rolling both ports back to t_n (FMU state
get/set), for strong coupling.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from models.presets import Preset
from models.slaves import CatenarySlave, PantographSlave

COUPLINGS = ("gauss-seidel", "jacobi")


class CatenaryPort(Protocol):
    def initialize(self, position: float, speed: float) -> None: ...
    def step(self, t: float, h: float, position: float, speed: float, contact_force: float) -> None: ...
    def outputs(self) -> dict[str, float]: ...
    def get_state(self): ...
    def set_state(self, state) -> None: ...
    def free_state(self, state) -> None: ...


class PantographPort(Protocol):
    def initialize(self, wire: dict[str, float], base: tuple[float, float], speed: float) -> None: ...
    def step(self, t: float, h: float, wire: dict[str, float], base: tuple[float, float], speed: float) -> None: ...
    def outputs(self) -> dict[str, float]: ...
    def get_state(self): ...
    def set_state(self, state) -> None: ...
    def free_state(self, state) -> None: ...


@dataclass
class Vehicle:
    """Constant speed (m/s) from a start position (m); ``roof(t) -> (z, ż)`` optional."""

    start: float
    speed: float
    roof: Callable[[float], tuple[float, float]] | None = None

    def position(self, t: float) -> float:
        return self.start + self.speed * t

    def base(self, t: float) -> tuple[float, float]:
        return self.roof(t) if self.roof else (0.0, 0.0)


class _DirectState:
    """State save/restore of a port around an in-process slave (``self.slave``)."""

    slave: CatenarySlave | PantographSlave

    def get_state(self):
        return self.slave.get_state()

    def set_state(self, state) -> None:
        self.slave.set_state(state)

    def free_state(self, state) -> None:
        pass


class _FmuState:
    """State save/restore of a port around an FMU instance (``self.fmu``)."""

    fmu: object

    def get_state(self):
        return self.fmu.get_state()

    def set_state(self, state) -> None:
        self.fmu.set_state(state)

    def free_state(self, state) -> None:
        self.fmu.free_state(state)


class DirectCatenary(_DirectState):
    """A :class:`CatenarySlave` behind the port protocol (no FMI)."""

    def __init__(self, slave: CatenarySlave):
        self.slave = slave

    def initialize(self, position: float, speed: float) -> None:
        self.slave.initialize(position, speed)

    def step(self, t, h, position, speed, contact_force) -> None:
        self.slave.do_step(h, position, speed, contact_force)

    def outputs(self) -> dict[str, float]:
        s = self.slave
        return {"wire_height": s.wire_height, "wire_velocity": s.wire_velocity,
                "predicted_height": s.predicted_height, "compliance": s.compliance}


class DirectPantograph(_DirectState):
    """A :class:`PantographSlave` behind the port protocol (no FMI)."""

    def __init__(self, slave: PantographSlave):
        self.slave = slave

    def initialize(self, wire, base, speed) -> None:
        self.slave.start(wire["wire_height"], speed, base[0], base[1])

    def step(self, t, h, wire, base, speed) -> None:
        self.slave.do_step(h, wire["wire_height"], wire["wire_velocity"], wire["predicted_height"],
                           wire["compliance"], base[0], base[1], speed)

    def outputs(self) -> dict[str, float]:
        return {"contact_force": self.slave.force, "head_height": self.slave.head_height}


@dataclass
class CoSimResult:
    """Exchanged signals at the communication points."""

    time: np.ndarray
    position: np.ndarray
    contact_force: np.ndarray
    head_height: np.ndarray
    wire_height: np.ndarray
    wall_time: float


def cosimulate(catenary: CatenaryPort, pantograph: PantographPort, vehicle: Vehicle, duration: float,
               exchange_period: float, coupling: str = "gauss-seidel", iterations: int = 0,
               explicit: bool = False, extrapolate: bool = True,
               progress: Callable[[int, int], None] | None = None) -> CoSimResult:
    """Run the co-simulation for ``duration`` s; ``explicit`` hides the catenary's compliance from
    the pantograph (plain explicit coupling, for comparison); ``extrapolate=False`` gives the
    Jacobi catenary the force of t_n as it is (as fixed-step importers such as libcosim do)."""
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling = {coupling!r}: choose from {', '.join(COUPLINGS)}")
    if not exchange_period > 0:
        raise ValueError(f"exchange_period = {exchange_period!r}: must be > 0")
    n_steps = int(round(duration / exchange_period))
    h = exchange_period
    wall0 = _time.perf_counter()
    catenary.initialize(vehicle.position(0.0), vehicle.speed)
    rec = np.zeros((n_steps + 1, 5))
    wire = dict(catenary.outputs())
    force_hist = [np.nan, np.nan]

    def wire_inputs(out: dict) -> dict:
        return {**out, "compliance": 0.0} if explicit else out

    report = max(1, n_steps // 100)
    for n in range(n_steps + 1):
        t = n * h
        if n == 0:
            pantograph.initialize(wire, vehicle.base(0.0), vehicle.speed)
            pan_out = pantograph.outputs()
        rec[n] = (t, vehicle.position(t), pan_out["contact_force"], pan_out["head_height"], wire["wire_height"])
        if n == n_steps:
            break
        states = (catenary.get_state(), pantograph.get_state()) if iterations else None
        force_hist = [force_hist[1], pan_out["contact_force"]]
        step_wire = wire_inputs(wire)
        for it in range(iterations + 1):
            if it:
                catenary.set_state(states[0])
                pantograph.set_state(states[1])
                # the wire over the step from the previous pass: linear from t_n to its t_{n+1} height
                step_wire = {**step_wire, "wire_velocity": (new_wire["wire_height"] - wire["wire_height"]) / h}
            if coupling == "gauss-seidel" or it:
                pantograph.step(t, h, step_wire, vehicle.base(t), vehicle.speed)
                new_pan = pantograph.outputs()
                catenary.step(t, h, vehicle.position(t), vehicle.speed, new_pan["contact_force"])
            else:
                f0, f1 = force_hist
                force = f1 if (np.isnan(f0) or not extrapolate) else 2 * f1 - f0
                catenary.step(t, h, vehicle.position(t), vehicle.speed, max(force, 0.0))
                pantograph.step(t, h, step_wire, vehicle.base(t), vehicle.speed)
                new_pan = pantograph.outputs()
            new_wire = catenary.outputs()
        if states:
            catenary.free_state(states[0])
            pantograph.free_state(states[1])
        pan_out = new_pan
        wire = new_wire
        if progress and (n + 1) % report == 0:
            progress(n + 1, n_steps)
    return CoSimResult(time=rec[:, 0], position=rec[:, 1], contact_force=rec[:, 2], head_height=rec[:, 3],
                       wire_height=rec[:, 4], wall_time=_time.perf_counter() - wall0)


def direct_ports(preset: Preset, dropper_model: str | None = None) -> tuple[DirectCatenary, DirectPantograph]:
    """In-process ports for a preset (no FMI)."""
    sim = preset.simulation
    return (DirectCatenary(CatenarySlave(preset, dropper_model)),
            DirectPantograph(PantographSlave(preset.pantograph, sim.time_step, sim.rho_inf)))


CATENARY_OUTPUTS = ["wire_height", "wire_velocity", "predicted_height", "compliance"]


class FmuCatenary(_FmuState):
    """The catenary FMU behind the port protocol (one setReal and one getReal a step)."""

    INPUTS = ["position", "speed", "contact_force"]

    def __init__(self, instance, parameters: dict):
        self.fmu = instance
        self.parameters = parameters
        self._in = instance.refs(self.INPUTS)
        self._out = instance.refs(CATENARY_OUTPUTS)

    def initialize(self, position: float, speed: float) -> None:
        self.fmu.setup(self.parameters, {"position": position, "speed": speed})

    def step(self, t, h, position, speed, contact_force) -> None:
        self.fmu.set_reals_by_ref(self._in, [float(position), float(speed), float(contact_force)])
        self.fmu.do_step(t, h)

    def outputs(self) -> dict[str, float]:
        return dict(zip(CATENARY_OUTPUTS, self.fmu.get_reals_by_ref(self._out)))


class FmuPantograph(_FmuState):
    """The pantograph FMU behind the port protocol (one setReal and one getReal a step)."""

    INPUTS = ["wire_height", "wire_velocity", "predicted_height", "wire_compliance",
              "base_displacement", "base_velocity", "speed"]

    def __init__(self, instance, parameters: dict):
        self.fmu = instance
        self.parameters = parameters
        self._in = instance.refs(self.INPUTS)
        self._out = instance.refs(["contact_force", "head_height"])

    @staticmethod
    def _values(wire, base, speed) -> list[float]:
        return [float(wire["wire_height"]), float(wire["wire_velocity"]), float(wire["predicted_height"]),
                float(wire["compliance"]), float(base[0]), float(base[1]), float(speed)]

    def initialize(self, wire, base, speed) -> None:
        self.fmu.setup(self.parameters, dict(zip(self.INPUTS, self._values(wire, base, speed))))

    def step(self, t, h, wire, base, speed) -> None:
        self.fmu.set_reals_by_ref(self._in, self._values(wire, base, speed))
        self.fmu.do_step(t, h)

    def outputs(self) -> dict[str, float]:
        f, z = self.fmu.get_reals_by_ref(self._out)
        return {"contact_force": f, "head_height": z}
