"""The co-simulation master: a fixed exchange period, Gauss–Seidel or Jacobi ordering.

It drives *ports*, a catenary and one pantograph per raised pantograph of the train, through a
small typed protocol (the records of :mod:`models.interface`), so the same loop steps FMUs through
fmpy (:class:`FmuCatenary`, :class:`FmuPantograph`) and, in tests, the slave classes of
:mod:`models.coupling.slaves` directly (:class:`DirectCatenary`, :class:`DirectPantograph`). Each
pantograph has its own contact port of the catenary. The built-in vehicle moves the pantographs at
constant speed, the leading one from its start position and the others at the train's offsets
behind it, with the car-roof motion of the preset's recorded CSV, if any.

Time is ``n·h`` from an integer counter. Gauss–Seidel: the pantographs step first with the
catenary's outputs at t_n (its height, velocity and the affine model of its next-step height at
each one's port), then the catenary steps with the pantographs' forces at t_{n+1}. Jacobi: both
step from t_n values, the catenary with the force extrapolated linearly from the last two exchanges
(``extrapolate``), or with the force of t_n as it is. ``iterations > 0`` repeats each exchange with
the newest values after rolling both ports back to t_n (FMU state get/set), for strong coupling."""
from __future__ import annotations

import dataclasses
import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, Literal, Protocol, TypeVar, get_args

import numpy as np

from master.fmu import FmuInstance
from models.coupling.case import preset_static_heads
from models.coupling.record import Recorder
from models.coupling.slaves import CatenarySlave, PantographSlave
from models.coupling.start import StaticHead
from models.interface import (
    CATENARY,
    PANTOGRAPH,
    PORT_INPUTS,
    BaseMotion,
    CatenaryInputs,
    HeadSignals,
    PantographInputs,
    WireSignals,
    port_name,
    record_names,
)
from models.params import ParameterError
from models.presets import Preset
from models.timegrid import step_count, whole_multiple
from models.train import Vehicle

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
    def initialize(self, positions: Sequence[float], speed: float) -> None: ...
    def step(self, t: float, h: float, inputs: Sequence[CatenaryInputs]) -> None: ...
    def outputs(self) -> tuple[WireSignals, ...]: ...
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
    """A :class:`CatenarySlave` behind the port protocol (no FMI), started against ``heads`` (one
    per pantograph), or unloaded (None)."""

    def __init__(self, slave: CatenarySlave, heads: Sequence[StaticHead] | None):
        self.slave = slave
        self.heads = heads

    def initialize(self, positions: Sequence[float], speed: float) -> None:
        self.slave.initialize(positions=positions, speed=speed, heads=self.heads)

    def step(self, t: float, h: float, inputs: Sequence[CatenaryInputs]) -> None:
        self.slave.do_step(h, inputs)

    def outputs(self) -> tuple[WireSignals, ...]:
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
    """The leading pantograph's head of ``preset`` (:func:`preset_static_heads`)."""
    return preset_static_heads(preset)[0]


def direct_ports(preset: Preset) -> tuple[DirectCatenary, list[DirectPantograph]]:
    """In-process ports for a preset (no FMI), the catenary started against the preset's pantographs."""
    sim = preset.simulation
    return (DirectCatenary(CatenarySlave(preset), preset_static_heads(preset)),
            [DirectPantograph(PantographSlave(p, time_step=sim.time_step, rho_inf=sim.rho_inf))
             for p in preset.pantographs])


# ---- FMU ports ----------------------------------------------------------------------------------

CATENARY_INPUTS = record_names(CatenaryInputs)
WIRE_OUTPUTS = record_names(WireSignals)
PANTOGRAPH_INPUTS = record_names(PantographInputs)
HEAD_OUTPUTS = record_names(HeadSignals)
assert set(CATENARY_INPUTS) <= set(CATENARY.names("input")) and set(WIRE_OUTPUTS) <= set(CATENARY.names("output"))
assert set(PANTOGRAPH_INPUTS) <= set(PANTOGRAPH.names("input")) and set(HEAD_OUTPUTS) <= set(PANTOGRAPH.names("output"))


def fmu_parameters(preset: Preset, preset_ref: str, *, results_folder: str = "", overrides: str = ""
                   ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The parameters of the catenary FMU and of each pantograph's FMU for ``preset`` (read by the
    FMUs from ``preset_ref``, a shipped name or a TOML file, changed by ``overrides``): the
    catenary starts statically pressed by the preset's pantograph heads."""
    catenary: dict[str, Any] = {"preset": preset_ref, "static_start": True, "results_folder": results_folder}
    for port, head in enumerate(preset_static_heads(preset)):
        catenary.update({port_name("head_free_height", port): head.free_height,
                         port_name("head_compliance", port): head.compliance,
                         port_name("contact_stiffness", port): head.contact_stiffness})
    pantographs: list[dict[str, Any]] = [{"preset": preset_ref} | ({"index": i + 1} if i else {})
                                         for i in range(preset.train.pantographs)]
    if overrides:
        catenary["overrides"] = overrides
        for par in pantographs:
            par["overrides"] = overrides
    return catenary, pantographs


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
    """The catenary FMU behind the port protocol, its ``count`` contact ports used (one setReal and
    one getReal a step)."""

    def __init__(self, instance: FmuInstance, parameters: dict[str, Any], count: int = 1):
        self.count = count
        self.INPUTS = ["speed"] + [port_name(n, k) for k in range(count) for n in PORT_INPUTS]
        self.OUTPUTS = [port_name(n, k) for k in range(count) for n in WIRE_OUTPUTS]
        super().__init__(instance, parameters)

    def initialize(self, positions: Sequence[float], speed: float) -> None:
        values = {"speed": speed} | {port_name("position", k): p for k, p in enumerate(positions)}
        self.fmu.setup(self.parameters, values)

    def step(self, t: float, h: float, inputs: Sequence[CatenaryInputs]) -> None:
        values = [inputs[0].speed]
        for port in inputs:
            values += [port.position, port.contact_force]
        self.fmu.set_reals_by_ref(self._in, values)
        self.fmu.do_step(t, h)

    def outputs(self) -> tuple[WireSignals, ...]:
        values = self.fmu.get_reals_by_ref(self._out)
        n = len(WIRE_OUTPUTS)
        return tuple(WireSignals(*values[k * n:(k + 1) * n]) for k in range(self.count))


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
    """Exchanged signals at the communication points (a structured array, time first; the
    per-pantograph fields have one column per pantograph, leading first)."""

    rows: np.ndarray
    wall_time: float

    @property
    def time(self) -> np.ndarray:
        return self.rows["time"]

    @property
    def position(self) -> np.ndarray:
        return self.rows["position"][:, 0]

    @property
    def contact_force(self) -> np.ndarray:
        """The leading pantograph's contact force, N."""
        return self.rows["contact_force"][:, 0]

    @property
    def contact_forces(self) -> np.ndarray:
        return self.rows["contact_force"]

    @property
    def head_height(self) -> np.ndarray:
        return self.rows["head_height"][:, 0]

    @property
    def wire_height(self) -> np.ndarray:
        return self.rows["wire_height"][:, 0]


def exchange_dtype(count: int) -> np.dtype:
    """The row of one communication point with ``count`` pantographs."""
    return np.dtype([("time", "f8"), ("position", "f8", (count,)), ("contact_force", "f8", (count,)),
                     ("head_height", "f8", (count,)), ("wire_height", "f8", (count,))])


def cosimulate(catenary: CatenaryPort, pantographs: Sequence[PantographPort], vehicle: Vehicle, *,
               duration: float, options: CouplingOptions, progress: Progress | None = None,
               interrupted: Callable[[], bool] | None = None) -> CoSimResult:
    """Run the co-simulation of the catenary and the pantographs (one per contact port, leading
    first) for ``duration`` s with ``options`` (its exchange period resolved, see
    :meth:`CouplingOptions.for_time_step`); ``progress(exchange, n_exchanges)`` is called now and then;
    ``interrupted()`` before every exchange: when true, the run stops with KeyboardInterrupt, between
    two FMU calls (see :func:`master.interrupt.deferred_interrupt`)."""
    h = options.exchange_period
    if h is None:
        raise ParameterError("exchange_period", h, "must be resolved with CouplingOptions.for_time_step")
    count = len(pantographs)
    if count != vehicle.count:
        raise ValueError(f"{count} pantographs for a vehicle of {vehicle.count}")
    n_steps = step_count(duration, h)
    gauss_seidel = options.coupling == "gauss-seidel"
    iterations = options.iterations
    wall0 = _time.perf_counter()
    speed = vehicle.speed
    ports = range(count)
    catenary.initialize(vehicle.positions(0.0), speed)
    rec = Recorder(exchange_dtype(count), capacity=n_steps + 1)
    wires = catenary.outputs()
    for k, pan in enumerate(pantographs):
        pan.initialize(PantographInputs.of(wires[k], vehicle.base(0.0, k), speed))
    heads = [pan.outputs() for pan in pantographs]
    force_hist = [[math.nan, math.nan] for _ in ports]
    report = max(1, n_steps // 100)
    for n in range(n_steps + 1):
        t = n * h
        positions = vehicle.positions(t)
        rec.append((t, positions, [x.contact_force for x in heads], [x.head_height for x in heads],
                    [w.wire_height for w in wires]))
        if n == n_steps:
            break
        if interrupted is not None and interrupted():
            raise KeyboardInterrupt
        states = (catenary.get_state(), [pan.get_state() for pan in pantographs]) if iterations else None
        for k in ports:
            force_hist[k] = [force_hist[k][1], heads[k].contact_force]
        step_wires = [w.explicit(h) for w in wires] if options.explicit else list(wires)
        bases = [vehicle.base(t, k) for k in ports]
        new_wires = wires
        new_heads = heads
        for it in range(iterations + 1):
            if states is not None and it:
                catenary.set_state(states[0])
                for pan, state in zip(pantographs, states[1], strict=True):
                    pan.set_state(state)
                # the wire over the step from the previous pass: linear from t_n to its t_{n+1} height
                for k in ports:
                    velocity = (new_wires[k].wire_height - wires[k].wire_height) / h
                    step_wires[k] = (step_wires[k]._replace(wire_velocity=velocity) if not options.explicit
                                     else wires[k]._replace(wire_velocity=velocity).explicit(h))
            if gauss_seidel or it:
                new_heads = []
                for k, pan in enumerate(pantographs):
                    pan.step(t, h, PantographInputs.of(step_wires[k], bases[k], speed))
                    new_heads.append(pan.outputs())
                catenary.step(t, h, [CatenaryInputs(positions[k], speed, new_heads[k].contact_force) for k in ports])
            else:
                forces = []
                for k in ports:
                    f0, f1 = force_hist[k]
                    forces.append(max(f1 if (math.isnan(f0) or not options.extrapolate) else 2 * f1 - f0, 0.0))
                catenary.step(t, h, [CatenaryInputs(positions[k], speed, forces[k]) for k in ports])
                new_heads = []
                for k, pan in enumerate(pantographs):
                    pan.step(t, h, PantographInputs.of(step_wires[k], bases[k], speed))
                    new_heads.append(pan.outputs())
            new_wires = catenary.outputs()
        if states is not None:
            catenary.free_state(states[0])
            for pan, state in zip(pantographs, states[1], strict=True):
                pan.free_state(state)
        heads = new_heads
        wires = new_wires
        if progress and (n + 1) % report == 0:
            progress(n + 1, n_steps)
    return CoSimResult(rec.rows, _time.perf_counter() - wall0)
