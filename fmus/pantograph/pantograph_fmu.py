"""FMI 2.0 co-simulation FMU of the lumped-mass pantograph (pythonfmu wrapper of
models.slaves.PantographSlave). The penalty contact spring lives here and is integrated with it.

Parameters: a preset (or TOML file) for the pantograph, optional comma-separated ``masses``,
``stiffnesses``, ``dampings`` and ``aero_coefficients`` lists, ``static_uplift`` and
``contact_stiffness`` (0, or -1 for the uplift, keeps the preset's), ``time_step``, and the wire
height to start against (``start_wire_height`` when ``use_start_wire_height``, else the input). Inputs: wire
height, velocity, predicted height and compliance from the catenary, car-roof motion, train speed.
Outputs: contact force and head height. Failures are logged and refused, never raised.
"""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Status

from fmu_state import SlaveStateMixin


def _floats(text):
    return [float(v) for v in text.replace(";", ",").split(",") if v.strip()]


class PantocatPantograph(SlaveStateMixin, Fmi2Slave):
    error_status = Fmi2Status.error
    author = "pantocat"
    description = "Lumped-mass pantograph with penalty contact of the pantocat simulator"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.preset = "seed-350"
        self.masses = ""
        self.stiffnesses = ""
        self.dampings = ""
        self.aero_coefficients = ""
        self.static_uplift = -1.0
        self.contact_stiffness = 0.0
        self.time_step = 0.0
        self.use_start_wire_height = False
        self.start_wire_height = 0.0
        self.wire_height = 0.0
        self.wire_velocity = 0.0
        self.predicted_height = 0.0
        self.wire_compliance = 0.0
        self.base_displacement = 0.0
        self.base_velocity = 0.0
        self.speed = 0.0
        self.contact_force = 0.0
        self.head_height = 0.0
        self._slave = None
        self._failed = None
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name in ("preset", "masses", "stiffnesses", "dampings", "aero_coefficients"):
            self.register_variable(String(name, **par))
        for name in ("static_uplift", "contact_stiffness", "time_step", "start_wire_height"):
            self.register_variable(Real(name, **par))
        self.register_variable(Boolean("use_start_wire_height", **par))
        for name in ("wire_height", "wire_velocity", "predicted_height", "wire_compliance",
                     "base_displacement", "base_velocity", "speed"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        self.register_variable(Real("contact_force", **out))
        self.register_variable(Real("head_height", **out))

    def exit_initialization_mode(self):
        try:
            from models.presets import load_preset
            from models.slaves import PantographSlave
            changes = {}
            for name in ("masses", "stiffnesses", "dampings", "aero_coefficients"):
                if getattr(self, name):
                    changes[f"pantograph.{name}"] = _floats(getattr(self, name))
            if self.static_uplift >= 0.0:
                changes["pantograph.static_uplift"] = self.static_uplift
            if self.contact_stiffness != 0.0:
                changes["pantograph.contact_stiffness"] = self.contact_stiffness
            if self.time_step != 0.0:
                changes["simulation.time_step"] = self.time_step
            preset = load_preset(self.preset).replace(**changes)
            sim = preset.simulation
            self._slave = PantographSlave(preset.pantograph, sim.time_step, sim.rho_inf)
            wire = self.start_wire_height if self.use_start_wire_height else self.wire_height
            self._slave.start(wire, self.speed, self.base_displacement, self.base_velocity)
            self.contact_force, self.head_height = self._slave.force, self._slave.head_height
        except Exception as err:
            self._fail(f"pantograph initialization failed: {err}")

    def do_step(self, current_time, step_size):
        if self._failed:
            return self._refuse(f"refusing to step: {self._failed}")
        try:
            self._slave.do_step(step_size, self.wire_height, self.wire_velocity, self.predicted_height,
                                self.wire_compliance, self.base_displacement, self.base_velocity, self.speed)
            self.contact_force, self.head_height = self._slave.force, self._slave.head_height
            return True
        except Exception as err:
            return self._refuse(f"pantograph step at t = {current_time} s refused: {err}")
