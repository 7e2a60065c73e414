"""The co-simulation master: a fixed exchange period, Gauss–Seidel or Jacobi ordering.

It drives two *ports*, a catenary and a pantograph, through a small typed protocol (the records of
:mod:`models.interface`), so the same loop steps FMUs through fmpy (:class:`FmuCatenary`,
:class:`FmuPantograph`) and, in tests, the slave classes of :mod:`models.coupling.slaves` directly
(:class:`DirectCatenary`, :class:`DirectPantograph`). The built-in vehicle moves the pantograph at
constant speed from its start position, with no roof motion.

Time is ``n·h`` from an integer counter. Gauss–Seidel: the pantograph steps first with the
catenary's outputs at t_n (its height, velocity and the affine model of its next-step height), then
the catenary steps with the pantograph's force at t_{n+1}. Jacobi: both step from t_n values, the
catenary with the force extrapolated linearly from the last two exchanges (``extrapolate``), or
with the force of t_n as it is. ``iterations > 0`` repeats each exchange with the newest values
after rolling both ports back to t_n (FMU state get/set), for strong coupling.
"""
from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, Literal, Protocol, TypeVar, get_args

import numpy as np

from master.fmu import FmuInstance
from models.coupling.record import Recorder
from models.coupling.slaves import CatenarySlave, PantographSlave
from models.coupling.start import StaticHead, static_head
from models.interface import (
    CATENARY,
    PANTOGRAPH,
    BaseMotion,
    CatenaryInputs,
    HeadSignals,
    PantographInputs,
    WireSignals,
    record_names,
)
from models.pantograph.model import PantographModel
from models.params import ParameterError
from models.presets import Preset
from models.timegrid import step_count, whole_multiple

Coupling = Literal["gauss-seidel", "jacobi"]
COUPLINGS: tuple[str, ...] = get_args(Coupling)
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class CouplingOptions:
    """How the master couples the units.

    exchange_period: s, a whole multiple of the internal time step (None: the time step itself);
    coupling: ``gauss-seidel`` or ``jacobi``; iterations: extra passes per exchange by state
    rollback; explicit: hide the catenary's compliance from the pantograph (plain explicit
    coupling, for comparison); extrapolate: give the Jacobi catenary the force extrapolated
    linearly from the last two exchanges (else the force of t_n, as fixed-step importers such as
    libcosim do)."""

    exchange_period: float | None = None
    coupling: str = "gauss-seidel"
    iterations: int = 0
    explicit: bool = False
    extrapolate: bool = True

    def __post_init__(self) -> None:
        if self.coupling not in COUPLINGS:
            raise ParameterError("coupling", self.coupling, f"choose from {', '.join(COUPLINGS)}")
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 0:
            raise ParameterError("iterations", self.iterations, "must be an integer >= 0")
        h = self.exchange_period
        if h is not None and not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
            raise ParameterError("exchange_period", h, "must be a finite number > 0")

    def for_time_step(self, time_step: float) -> CouplingOptions:
        """These options with the exchange period resolved for ``time_step`` and checked to be a whole
        multiple of it."""
        h = time_step if self.exchange_period is None else float(self.exchange_period)
        whole_multiple("exchange_period", h, time_step)
        return dataclasses.replace(self, exchange_period=h)


class CatenaryPort(Protocol):
    def initialize(self, position: float, speed: float) -> None: ...
    def step(self, t: float, h: float, inputs: CatenaryInputs) -> None: ...
    def outputs(self) -> WireSignals: ...
    def get_state(self) -> Any: ...
    def set_state(self, state: Any) -> None: ...
    def free_state(self, state: Any) -> None: ...


class PantographPort(Protocol):
    def initialize(self, inputs: PantographInputs) -> None: ...
    def step(self, t: float, h: float, inputs: PantographInputs) -> None: ...
    def outputs(self) -> HeadSignals: ...
    def get_state(self) -> Any: ...
    def set_state(self, state: Any) -> None: ...
    def free_state(self, state: Any) -> None: ...


NO_BASE_MOTION = BaseMotion(0.0, 0.0)


@dataclass(frozen=True)
class Vehicle:
    """Constant speed (m/s) from a start position (m), no roof motion."""

    start: float
    speed: float

    def position(self, t: float) -> float:
        return self.start + self.speed * t

    def base(self, t: float) -> BaseMotion:
        return NO_BASE_MOTION


# ---- in-process ports ---------------------------------------------------------------------------

SlaveT = TypeVar("SlaveT", CatenarySlave, PantographSlave)


class _DirectPort(Generic[SlaveT]):
    """State save/restore of a port around an in-process slave (``self.slave``)."""

    slave: SlaveT

    def get_state(self) -> Any:
        return self.slave.get_state()

    def set_state(self, state: Any) -> None:
        self.slave.set_state(state)

    def free_state(self, state: Any) -> None:
        pass


class DirectCatenary(_DirectPort[CatenarySlave]):
    """A :class:`CatenarySlave` behind the port protocol (no FMI), started against ``head``."""

    def __init__(self, slave: CatenarySlave, head: StaticHead | None):
        self.slave = slave
        self.head = head

    def initialize(self, position: float, speed: float) -> None:
        self.slave.initialize(position=position, speed=speed, head=self.head)

    def step(self, t: float, h: float, inputs: CatenaryInputs) -> None:
        self.slave.do_step(h, inputs)

    def outputs(self) -> WireSignals:
        return self.slave.outputs()


class DirectPantograph(_DirectPort[PantographSlave]):
    """A :class:`PantographSlave` behind the port protocol (no FMI)."""

    def __init__(self, slave: PantographSlave):
        self.slave = slave

    def initialize(self, inputs: PantographInputs) -> None:
        self.slave.start(wire_height=inputs.wire_height, speed=inputs.speed,
                         base=BaseMotion(inputs.base_displacement, inputs.base_velocity))

    def step(self, t: float, h: float, inputs: PantographInputs) -> None:
        self.slave.do_step(h, inputs)

    def outputs(self) -> HeadSignals:
        return self.slave.outputs()


def preset_static_head(preset: Preset) -> StaticHead:
    """The pantograph head of ``preset`` at its speed, as the catenary's static start needs it."""
    return static_head(PantographModel(preset.pantograph), preset.simulation.speed_kmh)


def direct_ports(preset: Preset) -> tuple[DirectCatenary, DirectPantograph]:
    """In-process ports for a preset (no FMI), the catenary started against the preset's pantograph."""
    sim = preset.simulation
    return (DirectCatenary(CatenarySlave(preset), preset_static_head(preset)),
            DirectPantograph(PantographSlave(preset.pantograph, time_step=sim.time_step, rho_inf=sim.rho_inf)))


# ---- FMU ports ----------------------------------------------------------------------------------

CATENARY_INPUTS = record_names(CatenaryInputs)
WIRE_OUTPUTS = record_names(WireSignals)
PANTOGRAPH_INPUTS = record_names(PantographInputs)
HEAD_OUTPUTS = record_names(HeadSignals)
assert set(CATENARY_INPUTS) <= set(CATENARY.names("input")) and set(WIRE_OUTPUTS) <= set(CATENARY.names("output"))
assert set(PANTOGRAPH_INPUTS) <= set(PANTOGRAPH.names("input")) and set(HEAD_OUTPUTS) <= set(PANTOGRAPH.names("output"))


def fmu_parameters(preset: Preset, preset_ref: str, *, results_folder: str = "", overrides: str = ""
                   ) -> tuple[dict[str, Any], dict[str, Any]]:
    """The parameters of the catenary and pantograph FMUs for ``preset`` (read by the FMUs from
    ``preset_ref``, a shipped name or a TOML file, changed by ``overrides``): the catenary starts
    statically pressed by the preset's pantograph head."""
    head = preset_static_head(preset)
    catenary = {"preset": preset_ref, "static_start": True, "head_free_height": head.free_height,
                "head_compliance": head.compliance, "contact_stiffness": head.contact_stiffness,
                "results_folder": results_folder}
    pantograph: dict[str, Any] = {"preset": preset_ref}
    if overrides:
        catenary["overrides"] = pantograph["overrides"] = overrides
    return catenary, pantograph


class _FmuPort:
    """A port around an FMU instance (``self.fmu``): the value references of its exchanged inputs
    and outputs, and state save/restore."""

    INPUTS: list[str]
    OUTPUTS: list[str]

    def __init__(self, instance: FmuInstance, parameters: dict[str, Any]):
        self.fmu = instance
        self.parameters = parameters
        self._in = instance.refs(self.INPUTS)
        self._out = instance.refs(self.OUTPUTS)

    def get_state(self) -> Any:
        return self.fmu.get_state()

    def set_state(self, state: Any) -> None:
        self.fmu.set_state(state)

    def free_state(self, state: Any) -> None:
        self.fmu.free_state(state)


class FmuCatenary(_FmuPort):
    """The catenary FMU behind the port protocol (one setReal and one getReal a step)."""

    INPUTS, OUTPUTS = CATENARY_INPUTS, WIRE_OUTPUTS

    def initialize(self, position: float, speed: float) -> None:
        self.fmu.setup(self.parameters, {"position": position, "speed": speed})

    def step(self, t: float, h: float, inputs: CatenaryInputs) -> None:
        self.fmu.set_reals_by_ref(self._in, inputs)          # a named tuple in the order of CATENARY_INPUTS
        self.fmu.do_step(t, h)

    def outputs(self) -> WireSignals:
        return WireSignals(*self.fmu.get_reals_by_ref(self._out))


class FmuPantograph(_FmuPort):
    """The pantograph FMU behind the port protocol (one setReal and one getReal a step)."""

    INPUTS, OUTPUTS = PANTOGRAPH_INPUTS, HEAD_OUTPUTS

    def initialize(self, inputs: PantographInputs) -> None:
        self.fmu.setup(self.parameters, inputs._asdict())

    def step(self, t: float, h: float, inputs: PantographInputs) -> None:
        self.fmu.set_reals_by_ref(self._in, inputs)          # a named tuple in the order of PANTOGRAPH_INPUTS
        self.fmu.do_step(t, h)

    def outputs(self) -> HeadSignals:
        return HeadSignals(*self.fmu.get_reals_by_ref(self._out))


# ---- the loop -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class CoSimResult:
    """Exchanged signals at the communication points (a structured array, time first)."""

    rows: np.ndarray
    wall_time: float

    @property
    def time(self) -> np.ndarray:
        return self.rows["time"]

    @property
    def position(self) -> np.ndarray:
        return self.rows["position"]

    @property
    def contact_force(self) -> np.ndarray:
        return self.rows["contact_force"]

    @property
    def head_height(self) -> np.ndarray:
        return self.rows["head_height"]

    @property
    def wire_height(self) -> np.ndarray:
        return self.rows["wire_height"]


EXCHANGE_DTYPE = np.dtype([("time", "f8"), ("position", "f8"), ("contact_force", "f8"), ("head_height", "f8"),
                           ("wire_height", "f8")])


def cosimulate(catenary: CatenaryPort, pantograph: PantographPort, vehicle: Vehicle, *, duration: float,
               options: CouplingOptions, progress: Progress | None = None,
               interrupted: Callable[[], bool] | None = None) -> CoSimResult:
    """Run the co-simulation for ``duration`` s with ``options`` (its exchange period resolved, see
    :meth:`CouplingOptions.for_time_step`); ``progress(exchange, n_exchanges)`` is called now and then;
    ``interrupted()`` before every exchange: when true, the run stops with KeyboardInterrupt, between
    two FMU calls (see :func:`master.interrupt.deferred_interrupt`)."""
    h = options.exchange_period
    if h is None:
        raise ParameterError("exchange_period", h, "must be resolved with CouplingOptions.for_time_step")
    n_steps = step_count(duration, h)
    gauss_seidel = options.coupling == "gauss-seidel"
    iterations = options.iterations
    wall0 = _time.perf_counter()
    speed = vehicle.speed
    catenary.initialize(vehicle.position(0.0), speed)
    rec = Recorder(EXCHANGE_DTYPE, capacity=n_steps + 1)
    wire = catenary.outputs()
    pantograph.initialize(PantographInputs.of(wire, vehicle.base(0.0), speed))
    pan_out = pantograph.outputs()
    force_hist = [math.nan, math.nan]
    report = max(1, n_steps // 100)
    for n in range(n_steps + 1):
        t = n * h
        rec.append((t, vehicle.position(t), pan_out.contact_force, pan_out.head_height, wire.wire_height))
        if n == n_steps:
            break
        if interrupted is not None and interrupted():
            raise KeyboardInterrupt
        states = (catenary.get_state(), pantograph.get_state()) if iterations else None
        force_hist = [force_hist[1], pan_out.contact_force]
        step_wire = wire.explicit(h) if options.explicit else wire
        base, position = vehicle.base(t), vehicle.position(t)
        new_wire = wire
        for it in range(iterations + 1):
            if states is not None and it:
                catenary.set_state(states[0])
                pantograph.set_state(states[1])
                # the wire over the step from the previous pass: linear from t_n to its t_{n+1} height
                velocity = (new_wire.wire_height - wire.wire_height) / h
                step_wire = (step_wire._replace(wire_velocity=velocity) if not options.explicit
                             else wire._replace(wire_velocity=velocity).explicit(h))
            if gauss_seidel or it:
                pantograph.step(t, h, PantographInputs.of(step_wire, base, speed))
                new_pan = pantograph.outputs()
                catenary.step(t, h, CatenaryInputs(position, speed, new_pan.contact_force))
            else:
                f0, f1 = force_hist
                force = f1 if (math.isnan(f0) or not options.extrapolate) else 2 * f1 - f0
                catenary.step(t, h, CatenaryInputs(position, speed, max(force, 0.0)))
                pantograph.step(t, h, PantographInputs.of(step_wire, base, speed))
                new_pan = pantograph.outputs()
            new_wire = catenary.outputs()
        if states is not None:
            catenary.free_state(states[0])
            pantograph.free_state(states[1])
        pan_out = new_pan
        wire = new_wire
        if progress and (n + 1) % report == 0:
            progress(n + 1, n_steps)
    return CoSimResult(rec.rows, _time.perf_counter() - wall0)
