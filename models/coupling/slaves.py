"""Co-simulation slaves: the catenary and the pantograph as separately stepped units.

These are the FMUs' logic without any FMI code (``fmus/`` wraps them with pythonfmu; the master and
the tests can also drive them directly). Both advance with a fixed internal step; an exchange period
is a whole number of internal steps. What they exchange is declared in :mod:`models.interface`.

Coupling through the contact (DESIGN.md). The catenary publishes, besides its contact-wire height
and velocity at the pantograph, an affine model of that height at the end of the next step,
``z = predicted_height + wire_compliance·F`` (from its factorized effective matrix, linearized at
the last contact force, with the droppers' slack state at that force). With it the pantograph
solves the penalty contact implicitly; the catenary then takes the resulting force. With one
internal step per exchange this reproduces the monolithic step exactly, unless a dropper changes
state between the two forces (where the wire is held, at the line's pinned ends, the compliance is 0
and the model still exact). Explicit coupling is the same model with compliance 0 and the predicted
height extrapolated from the wire's height and velocity (:meth:`WireSignals.explicit`); with several
internal steps per exchange the pantograph extrapolates the wire from its height and velocity.
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from models.catenary.model import CatenaryModel
from models.catenary.stepper import CatenaryStepper
from models.contact import implicit_contact_force
from models.coupling.record import CatenaryProbe
from models.coupling.start import PantographStatics, StaticHead, static_equilibrium
from models.integrators import GeneralizedAlpha
from models.interface import BaseMotion, CatenaryInputs, HeadSignals, PantographInputs, WireSignals, port_name
from models.pantograph.model import PantographModel, PantographStepper
from models.pantograph.params import PantographParams
from models.params import ParameterError
from models.presets import Preset
from models.timegrid import on_line, whole_multiple

FIELDS_FILE = "catenary_fields.npz"
#: largest jump of the position input from where the catenary's last step ended, m
POSITION_TOLERANCE = 1e-6
#: the largest contact force the catenary takes, N (a pantograph presses with 50–500 N)
MAX_CONTACT_FORCE = 1e5


class SlaveError(ValueError):
    """A bad parameter or input given to a slave (the FMU turns it into a logged error)."""


@functools.lru_cache(maxsize=64)
def _substeps(step: float, dt: float) -> int:
    try:
        return whole_multiple("step size", step, dt, "the internal step")
    except ParameterError as err:
        raise SlaveError(str(err)) from None


class CatenarySlave:
    """The catenary as a co-simulation slave, with one contact port per pantograph of the preset's
    train (``train.pantographs``; port 1 is the leading pantograph).

    Inputs per step, one :class:`~models.interface.CatenaryInputs` per port: pantograph position
    (m) and speed along the line (m/s) at the start of the step, upward contact force (N, held over
    the step). Outputs at the communication point, one :class:`~models.interface.WireSignals` per
    port: contact wire height and vertical velocity at the pantograph, the affine model of the next
    step's height; and monitors: the slack-dropper count, the uplift at the support nearest the
    leading pantograph and the forces of the droppers of one monitored span. Every internal step is
    recorded for :meth:`write_fields`.

    Several ports: the next-step heights are affine in all the contact forces, z = z0 + C·F with a
    symmetric C; port i publishes its own compliance C_ii and the predicted height z0_i with the
    other ports' terms taken at their last forces, Σ_{j≠i} C_ij·F_j. C_ij is at round-off for
    pantographs 10 m or more apart (``benchmarks/multiple.py`` measures C_ij/√(C_ii·C_jj)), so each
    pantograph solving its own contact reproduces the coupled step; closer, the cross terms lag by
    one step.
    """

    def __init__(self, preset: Preset, *, monitor_span: int = 3):
        self.preset = preset
        sim = preset.simulation
        self.dt = sim.time_step
        self.contacts = preset.train.pantographs
        self.model = CatenaryModel(preset.catenary, sim.dropper_model)
        self.stepper = CatenaryStepper(self.model, self.dt, GeneralizedAlpha.from_rho_inf(sim.rho_inf), self.contacts)
        line = preset.catenary.line
        if not 1 <= monitor_span <= line.n_spans:
            raise SlaveError(f"monitor_span = {monitor_span}: must lie in [1, {line.n_spans}]")
        self.probe = CatenaryProbe(self.model, contacts=self.contacts)
        st = self.model.stations
        self.monitored = np.flatnonzero(st.dropper_span == monitor_span - 1)
        self._reg_x = self.probe.layout.support_x
        self.step_index = 0
        #: each pantograph's position (m) and contact force (N) at the current time (plain floats)
        self.positions: list[float] = list(preset.start_positions())
        self.speed = sim.speed
        self.forces: list[float] = [0.0] * self.contacts
        self.predicted_heights = np.zeros(self.contacts)
        self.wire_compliances = np.zeros(self.contacts)
        self._outputs: tuple[WireSignals, ...] | None = None

    # ---- life cycle -----------------------------------------------------------------------------
    def initialize(self, *, positions: Sequence[float], speed: float, heads: Sequence[StaticHead | None] | None
                   ) -> np.ndarray:
        """Start at rest in static equilibrium with the pantographs at ``positions`` (one per port):
        pressed by the pantograph ``heads`` (one per port, None for a port that does not press),
        or unloaded (None). Returns the static contact forces (N)."""
        if len(positions) != self.contacts:
            raise SlaveError(f"{len(positions)} positions given for {self.contacts} contact ports")
        for i, position in enumerate(positions):
            self._check_position(i, position)
        self.positions, self.speed = [float(p) for p in positions], float(speed)
        heads = [None] * self.contacts if heads is None else list(heads)
        if len(heads) != self.contacts:
            raise SlaveError(f"{len(heads)} pantograph heads given for {self.contacts} contact ports")
        x, lam, forces = static_equilibrium(self.model, self.positions, heads)
        self.stepper.set_static_state(x, lam, forces, self.positions)
        self.forces = [float(f) for f in forces]
        self.step_index = 0
        self.probe.recorder.truncate(0)
        self.probe.record(self.stepper, 0.0, self.positions)
        self._prepare()
        return np.array(self.forces)

    @property
    def position(self) -> float:
        """The leading pantograph's position, m."""
        return float(self.positions[0])

    @property
    def force(self) -> float:
        """The leading pantograph's contact force, N."""
        return float(self.forces[0])

    def _check_position(self, port: int, position: float) -> None:
        """A finite position: on the line [0, L], or off it, before (a trailing pantograph not yet on
        it) or past its end (a leading one), where the pantograph meets the rigid wire of the end."""
        if not math.isfinite(position):
            raise SlaveError(f"{port_name('position', port)} = {position!r} m: must be finite")

    def _prepare(self) -> None:
        """Predict the next internal step (positions advanced by one internal step)."""
        length = self.model.length
        nxt = [on_line(p + self.speed * self.dt, length) for p in self.positions]
        self._publish(*self.stepper.exchange(self.forces, nxt, finish=False))

    def _publish(self, z0: np.ndarray, c: np.ndarray) -> None:
        """Take the affine model z = z0 + C·F of the next step's heights (:meth:`CatenaryStepper.exchange`)."""
        self._outputs = None
        self.wire_compliances = c.diagonal().copy()
        if self.contacts == 1:
            self.predicted_heights = z0
            return
        cross = c - np.diag(self.wire_compliances)
        self.predicted_heights = z0 + cross @ np.array(self.forces)

    def do_step(self, step: float, inputs: Sequence[CatenaryInputs]) -> None:
        """Advance by ``step`` (a whole number of internal steps); ``inputs``: one record per port."""
        k = _substeps(step, self.dt)
        if len(inputs) != self.contacts:
            raise SlaveError(f"{len(inputs)} port inputs given for {self.contacts} contact ports")
        speed = inputs[0].speed
        if not math.isfinite(speed):
            raise SlaveError(f"speed = {speed!r} m/s: must be finite")
        length = self.model.length
        starts: list[float] = []
        forces: list[float] = []
        for i, port in enumerate(inputs):
            force = port.contact_force
            if not 0.0 <= force <= MAX_CONTACT_FORCE:           # NaN fails too
                name = port_name("contact_force", i)
                if not math.isfinite(force):
                    raise SlaveError(f"{name} = {force!r} N: must be finite")
                raise SlaveError(f"{name} = {force!r} N: an upward force of at most {MAX_CONTACT_FORCE:g} N "
                                 "is expected")
            position = on_line(port.position, length)
            self._check_position(i, position)
            if abs(position - self.positions[i]) > POSITION_TOLERANCE:
                raise SlaveError(f"{port_name('position', i)} = {position!r} m: the catenary has it at "
                                 f"{self.positions[i]!r} m after its last step at the speed input "
                                 f"{self.speed!r} m/s (the pantographs start at the preset's "
                                 "simulation.start_position less their train offsets; the position inputs must "
                                 "follow on from there at the speed input)")
            self._check_position(i, on_line(position + speed * step, length))
            starts.append(float(position))
            forces.append(float(force))
        stepper = self.stepper
        response = None
        for j in range(k):
            xp = [on_line(p + speed * (j + 1) * self.dt, length) for p in starts]
            if not stepper.predicted_for(xp):
                stepper.exchange(forces, xp, finish=False)   # else the last exchange predicted this step
            if j + 1 < k:
                nxt = [on_line(p + speed * (j + 2) * self.dt, length) for p in starts]
            else:                                            # the next exchange's first step
                nxt = [on_line(on_line(p + speed * step, length) + speed * self.dt, length) for p in starts]
            response = stepper.exchange(forces, nxt)
            self.step_index += 1
            self.probe.record(stepper, self.step_index * self.dt, xp)
        self.positions = [on_line(p + speed * step, length) for p in starts]
        self.speed, self.forces = float(speed), forces
        if response is not None:
            self._publish(*response)

    # ---- outputs --------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.step_index * self.dt

    def outputs(self) -> tuple[WireSignals, ...]:
        """One record per port (made once per communication point: the FMU reads them one by one)."""
        if self._outputs is None:
            st = self.stepper
            self._outputs = tuple(WireSignals(float(st.wire_heights[i]), float(st.wire_velocities[i]),
                                              float(self.predicted_heights[i]), float(self.wire_compliances[i]))
                                  for i in range(self.contacts))
        return self._outputs

    @property
    def wire_height(self) -> float:
        """Contact wire height at the leading pantograph (m above its support height) at the current time."""
        return float(self.stepper.wire_heights[0])

    @property
    def wire_velocity(self) -> float:
        return float(self.stepper.wire_velocities[0])

    @property
    def slack_droppers(self) -> int:
        return self.probe.slack_droppers(self.stepper)

    @property
    def uplift_nearest_support(self) -> float:
        if self._reg_x.size == 0:
            return 0.0
        i = int(np.argmin(np.abs(self._reg_x - self.position)))
        return float(self.stepper.x[self.probe.registration[i]])

    def monitored_dropper_forces(self) -> np.ndarray:
        return self.stepper.element_forces()[self.probe.droppers][self.monitored]

    # ---- state ----------------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        return {"stepper": self.stepper.get_state(), "step_index": self.step_index,
                "positions": list(self.positions), "speed": self.speed, "forces": list(self.forces),
                "n_fields": len(self.probe.recorder), "predicted_heights": self.predicted_heights.copy(),
                "wire_compliances": self.wire_compliances.copy()}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state saved by this instance. The recorded fields of earlier steps live in the
        instance that recorded them, so a state from later than the current record is refused."""
        if state["n_fields"] > len(self.probe.recorder):
            raise SlaveError(f"cannot restore a state of step {state['step_index']}: this instance has recorded "
                             f"only {len(self.probe.recorder)} steps")
        self.stepper.restore(state["stepper"])
        self.step_index = state["step_index"]
        self.positions, self.speed = list(state["positions"]), state["speed"]
        self.forces = list(state["forces"])
        self.probe.recorder.truncate(state["n_fields"])
        self.predicted_heights = state["predicted_heights"].copy()
        self.wire_compliances = state["wire_compliances"].copy()
        self._outputs = None

    def write_fields(self, folder: str | Path) -> Path:
        """Write every internal step's record (:class:`~models.coupling.record.CatenaryProbe`) to
        ``folder/catenary_fields.npz``; returns the path."""
        return self.probe.write(Path(folder) / FIELDS_FILE)


class PantographSlave:
    """The pantograph as a co-simulation slave; the penalty contact is integrated here.

    Inputs per step (:class:`~models.interface.PantographInputs`): contact wire height and velocity
    at the communication point, the catenary's affine model of the next step's height (predicted
    height, compliance; compliance 0 = explicit), car-roof displacement and velocity, train speed
    (m/s). Outputs (:class:`~models.interface.HeadSignals`): contact force (N) and head height (m,
    above the contact wire's support height). At its first step the pantograph starts in static
    equilibrium against the wire height it is given.
    """

    def __init__(self, params: PantographParams, *, time_step: float, rho_inf: float = 0.9):
        self.params = params
        self.dt = time_step
        self.model = PantographModel(params)
        self.stepper = PantographStepper(self.model, time_step, GeneralizedAlpha.from_rho_inf(rho_inf))
        self.started = False
        self.force = 0.0
        self.step_index = 0
        self._load_key: tuple[float, float, float] | None = None
        self._load_value = np.zeros(self.model.n)

    def _load(self, speed: float, zb: float, vb: float) -> np.ndarray:
        key = (speed, zb, vb)
        if key != self._load_key:                      # constant speed, no roof motion: reuse
            self._load_key, self._load_value = key, self.model.load(self.model.uplift(speed * 3.6), zb, vb)
        return self._load_value

    def static_head(self, speed: float, base: BaseMotion = BaseMotion(0.0, 0.0)) -> StaticHead:
        """The head as the catenary's static start needs it, at train speed ``speed`` (m/s)."""
        return PantographStatics.of(self.model, speed * 3.6, base.base_displacement, base.base_velocity).head

    def start(self, *, wire_height: float, speed: float, base: BaseMotion = BaseMotion(0.0, 0.0)) -> None:
        """Static equilibrium pressed against a wire at ``wire_height``."""
        statics = PantographStatics.of(self.model, speed * 3.6, base.base_displacement, base.base_velocity)
        force = statics.head.force(wire_height)
        statics.start(self.stepper, force)
        self._load(speed, base.base_displacement, base.base_velocity)
        self.force = force
        self.started = True

    def do_step(self, step: float, inputs: PantographInputs) -> None:
        k = _substeps(step, self.dt)
        i = inputs
        if not all(map(math.isfinite, inputs)):
            raise SlaveError(f"inputs must be finite, got {inputs}")
        if i.wire_compliance < 0:
            raise SlaveError(f"wire_compliance = {i.wire_compliance!r} m/N: must be >= 0")
        if not self.started:
            self.start(wire_height=i.wire_height, speed=i.speed, base=BaseMotion(i.base_displacement, i.base_velocity))
        affine = k == 1           # the catenary's model is of one internal step: else extrapolate the wire
        k_n = self.params.contact_stiffness
        force = self.force
        for j in range(k):
            load = self._load(i.speed, i.base_displacement + i.base_velocity * (j + 1) * self.dt, i.base_velocity)
            head_free = self.stepper.predict(load)
            if affine:
                wire_free, c_wire = i.predicted_height, i.wire_compliance
            else:
                wire_free, c_wire = i.wire_height + i.wire_velocity * (j + 1) * self.dt, 0.0
            force = implicit_contact_force(head_free, wire_free, self.stepper.compliance, c_wire, k_n)
            self.stepper.finish(force)
            self.step_index += 1
        self.force = force

    def outputs(self) -> HeadSignals:
        return HeadSignals(self.force, self.head_height)

    @property
    def time(self) -> float:
        return self.step_index * self.dt

    @property
    def head_height(self) -> float:
        return float(self.stepper.q[0])

    def get_state(self) -> dict[str, Any]:
        return {"stepper": self.stepper.get_state(), "started": self.started, "force": self.force,
                "step_index": self.step_index}

    def set_state(self, state: dict[str, Any]) -> None:
        self.stepper.restore(state["stepper"])
        self.started, self.force, self.step_index = state["started"], state["force"], state["step_index"]
