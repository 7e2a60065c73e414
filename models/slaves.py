"""Co-simulation slaves: the catenary and the pantograph as separately stepped units.

These are the FMUs' logic without any FMI code (``fmus/`` wraps them with pythonfmu; the master and
the tests can also drive them directly). Both advance with a fixed internal step; an exchange period
is a whole number of internal steps.

Coupling through the contact (DESIGN.md). The catenary publishes, besides its contact-wire height
and velocity at the pantograph, an affine model of that height at the end of the next step,
``z = predicted_height + compliance·F`` (from its factorized effective matrix, linearized at the last
contact force, with the droppers' slack state at that force). With it the pantograph solves the
penalty contact implicitly; the catenary then takes the resulting force. With one internal step per
exchange this reproduces the monolithic step exactly, unless a dropper changes state between the
two forces. ``compliance = 0`` (or several internal steps per exchange) falls back to an explicit
wire extrapolated from its height and velocity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from models.catenary.dynamics import CatenaryStepper, static_equilibrium
from models.catenary.model import DROPPER, SUPPORT, CatenaryModel
from models.contact import implicit_contact_force
from models.integrators import GeneralizedAlpha
from models.pantograph.model import PantographModel, PantographStepper
from models.pantograph.params import PantographParams
from models.presets import Preset


class SlaveError(ValueError):
    """A bad parameter or input given to a slave (the FMU turns it into a logged error)."""


def _substeps(step: float, dt: float) -> int:
    k = int(round(step / dt))
    if k < 1 or abs(k * dt - step) > 1e-9 * max(step, dt):
        raise SlaveError(f"step size {step!r} s is not a whole multiple of the internal step {dt!r} s")
    return k


@dataclass
class _Fields:
    time: list = field(default_factory=list)
    dropper_force: list = field(default_factory=list)
    support_uplift: list = field(default_factory=list)
    support_force: list = field(default_factory=list)
    slack: list = field(default_factory=list)

    def truncate(self, n: int) -> None:
        for v in self.__dict__.values():
            del v[n:]


class CatenarySlave:
    """The catenary as a co-simulation slave.

    Inputs per step: pantograph position (m) and speed along the line (m/s) at the start of the
    step, upward contact force (N, held over the step). Outputs at the communication point: contact
    wire height and vertical velocity at the pantograph, the affine model of the next step's height,
    the slack-dropper count, the uplift at the nearest registration point and the forces of the
    droppers of one monitored span. Every internal step's dropper forces and support uplift are
    kept for :meth:`write_fields`.
    """

    def __init__(self, preset: Preset, dropper_model: str | None = None, monitor_span: int = 3):
        self.preset = preset
        self.dropper_model = dropper_model or preset.simulation.dropper_model
        sim = preset.simulation
        self.dt = sim.time_step
        self.model = CatenaryModel(preset.catenary, self.dropper_model)
        self.stepper = CatenaryStepper(self.model, self.dt, GeneralizedAlpha.from_rho_inf(sim.rho_inf))
        line = preset.catenary.line
        if not 1 <= monitor_span <= line.n_spans:
            raise SlaveError(f"monitor_span = {monitor_span}: must lie in [1, {line.n_spans}]")
        bl = self.model.bilinear
        self._drop = np.flatnonzero(bl.kind == DROPPER)
        self._sup = np.flatnonzero(bl.kind == SUPPORT)
        st = self.model.stations
        self.monitored = np.flatnonzero(st.dropper_span == monitor_span - 1)
        self._reg = self.model.registration_dofs()
        self._reg_x = st.x[st.support[1:-1]]
        self.step_index = 0
        self.position = sim.start_position
        self.speed = sim.speed
        self.force = 0.0
        self.fields = _Fields()
        self._prepared: float | None = None
        self.predicted_height = 0.0
        self.compliance = 0.0

    # ---- life cycle -----------------------------------------------------------------------------
    def initialize(self, position: float, speed: float, static_start: bool = True) -> float:
        """Start at rest in static equilibrium at ``position``: pressed by the preset's pantograph
        (``static_start``) or unloaded. Returns the static contact force (N)."""
        self._check_position(position)
        self.position, self.speed = float(position), float(speed)
        force = 0.0
        if static_start:
            pan = PantographModel(self.preset.pantograph)
            q_free, dq_df = pan.static_response(pan.load(pan.uplift(self.speed * 3.6)))
            x, lam, force = static_equilibrium(self.model, position, q_free[0], -dq_df[0],
                                               self.preset.pantograph.contact_stiffness)
        else:
            x, lam = np.zeros(self.model.n_dof), np.zeros(self.model.bilinear.n)
        self.stepper.set_static_state(x, lam, force, position)
        self.force = force
        self.step_index = 0
        self.fields = _Fields()
        self._record()
        self._prepare()
        return force

    def _check_position(self, position: float) -> None:
        if not math.isfinite(position) or not 0.0 <= position <= self.model.length:
            raise SlaveError(f"position = {position!r} m: outside the line [0, {self.model.length}] m")

    def _prepare(self) -> None:
        """Predict the next internal step (position advanced by one internal step)."""
        nxt = self.position + self.speed * self.dt
        if not 0.0 <= nxt <= self.model.length:
            self.predicted_height, self.compliance, self._prepared = self.wire_height, 0.0, None
            return
        self.stepper.predict(nxt)
        self.predicted_height, self.compliance = self.stepper.affine_response(self.force)
        self._prepared = nxt

    def do_step(self, step: float, position: float, speed: float, contact_force: float) -> None:
        """Advance by ``step`` (a whole number of internal steps)."""
        k = _substeps(step, self.dt)
        if not math.isfinite(contact_force) or not math.isfinite(speed):
            raise SlaveError(f"contact_force = {contact_force!r} N, speed = {speed!r} m/s: must be finite")
        self._check_position(position)
        end = position + speed * step
        self._check_position(end)
        for j in range(k):
            xp = position + speed * (j + 1) * self.dt
            if self._prepared is None or abs(self._prepared - xp) > 1e-9:
                self.stepper.predict(xp)      # else the prediction of _prepare() is this step's
            self._prepared = None
            self.stepper.solve_force(float(contact_force))
            self.step_index += 1
            self._record()
        self.position, self.speed, self.force = end, float(speed), float(contact_force)
        self._prepare()

    # ---- outputs --------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.step_index * self.dt

    @property
    def wire_height(self) -> float:
        """Contact wire height at the pantograph (m above its support height) at the current time."""
        return self.stepper.contact_wire_height

    @property
    def wire_velocity(self) -> float:
        return self.stepper.contact_wire_velocity

    @property
    def slack_droppers(self) -> int:
        return int(np.count_nonzero(self.stepper.lam[self._drop] > 0))

    @property
    def uplift_nearest_support(self) -> float:
        if self._reg.size == 0:
            return 0.0
        i = int(np.argmin(np.abs(self._reg_x - self.position)))
        return float(self.stepper.x[self._reg[i]])

    def monitored_dropper_forces(self) -> np.ndarray:
        return self.stepper.element_forces()[self._drop][self.monitored]

    def _record(self) -> None:
        forces = self.stepper.element_forces()
        f = self.fields
        f.time.append(self.step_index * self.dt)
        f.dropper_force.append(forces[self._drop])
        f.support_force.append(forces[self._sup])
        f.support_uplift.append(self.stepper.x[self._reg].copy())
        f.slack.append(int(np.count_nonzero(self.stepper.lam[self._drop] > 0)))

    # ---- state ----------------------------------------------------------------------------------
    def get_state(self) -> dict:
        return {"stepper": self.stepper.get_state(), "step_index": self.step_index,
                "position": self.position, "speed": self.speed, "force": self.force,
                "n_fields": len(self.fields.time),
                "predicted_height": self.predicted_height, "compliance": self.compliance}

    def set_state(self, state: dict) -> None:
        """Restore a state saved by this instance. The recorded fields of earlier steps live in the
        instance that recorded them, so a state from later than the current record is refused."""
        if state["n_fields"] > len(self.fields.time):
            raise SlaveError(f"cannot restore a state of step {state['step_index']}: this instance has recorded "
                             f"only {len(self.fields.time)} steps")
        self.stepper.restore(state["stepper"])
        self.step_index = state["step_index"]
        self.position, self.speed, self.force = state["position"], state["speed"], state["force"]
        self.fields.truncate(state["n_fields"])
        self.predicted_height, self.compliance = state["predicted_height"], state["compliance"]
        self._prepared = None        # the stepper's prediction buffers belong to another state

    def write_fields(self, folder: str | Path) -> Path:
        """Write every internal step's dropper forces and support quantities to
        ``folder/catenary_fields.npz``; returns the path."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        st = self.model.stations
        path = folder / "catenary_fields.npz"
        tmp = folder / ".catenary_fields.tmp.npz"
        f = self.fields
        np.savez_compressed(
            tmp, time=np.array(f.time), dropper_force=np.array(f.dropper_force),
            support_force=np.array(f.support_force), support_uplift=np.array(f.support_uplift),
            slack_droppers=np.array(f.slack), dropper_x=st.x[st.dropper], dropper_span=st.dropper_span,
            dropper_index=st.dropper_index, dropper_static_force=self.model.shape.dropper_force,
            support_x=self._reg_x)
        tmp.replace(path)
        return path


class PantographSlave:
    """The pantograph as a co-simulation slave; the penalty contact is integrated here.

    Inputs per step: contact wire height and velocity at the communication point, the catenary's
    affine model of the next step's height (predicted height, compliance; compliance 0 = explicit),
    car-roof displacement and velocity, train speed (m/s). Outputs: contact force (N) and head height
    (m, above the contact wire's support height). At its first step the pantograph starts in static
    equilibrium against the wire height it is given.
    """

    def __init__(self, params: PantographParams, time_step: float, rho_inf: float = 0.9):
        self.params = params
        self.dt = time_step
        self.model = PantographModel(params)
        self.stepper = PantographStepper(self.model, time_step, GeneralizedAlpha.from_rho_inf(rho_inf))
        self.started = False
        self.force = 0.0
        self.step_index = 0
        self._load_key: tuple | None = None
        self._load_value = np.zeros(self.model.n)

    def _load(self, speed: float, zb: float, vb: float) -> np.ndarray:
        key = (speed, zb, vb)
        if key != self._load_key:                      # constant speed, no roof motion: reuse
            self._load_key, self._load_value = key, self.model.load(self.model.uplift(speed * 3.6), zb, vb)
        return self._load_value

    def start(self, wire_height: float, speed: float, zb: float = 0.0, vb: float = 0.0) -> None:
        """Static equilibrium pressed against a wire at ``wire_height``."""
        load = self._load(speed, zb, vb)
        q_free, dq_df = self.model.static_response(load)
        force = implicit_contact_force(q_free[0], wire_height, -dq_df[0], 0.0, self.params.contact_stiffness)
        self.stepper.set_state(q_free + dq_df * force, np.zeros(self.model.n), load, force)
        self.force = force
        self.started = True

    def do_step(self, step: float, wire_height: float, wire_velocity: float, predicted_height: float,
                compliance: float, base_displacement: float = 0.0, base_velocity: float = 0.0,
                speed: float = 0.0) -> None:
        k = _substeps(step, self.dt)
        values = (wire_height, wire_velocity, predicted_height, compliance, base_displacement, base_velocity, speed)
        if not all(math.isfinite(v) for v in values):
            raise SlaveError(f"inputs must be finite, got {values}")
        if compliance < 0:
            raise SlaveError(f"wire_compliance = {compliance!r} m/N: must be >= 0")
        if not self.started:
            self.start(wire_height, speed, base_displacement, base_velocity)
        implicit = compliance > 0.0 and k == 1
        k_n = self.params.contact_stiffness
        for j in range(k):
            load = self._load(speed, base_displacement + base_velocity * (j + 1) * self.dt, base_velocity)
            head_free = self.stepper.predict(load)
            if implicit:
                wire_free, c_wire = predicted_height, compliance
            else:
                wire_free, c_wire = wire_height + wire_velocity * (j + 1) * self.dt, 0.0
            force = implicit_contact_force(head_free, wire_free, self.stepper.compliance, c_wire, k_n)
            self.stepper.finish(force)
            self.step_index += 1
        self.force = force

    @property
    def head_height(self) -> float:
        return float(self.stepper.q[0])

    def get_state(self) -> dict:
        return {"stepper": self.stepper.get_state(), "started": self.started, "force": self.force,
                "step_index": self.step_index}

    def set_state(self, state: dict) -> None:
        self.stepper.restore(state["stepper"])
        self.started, self.force, self.step_index = state["started"], state["force"], state["step_index"]
