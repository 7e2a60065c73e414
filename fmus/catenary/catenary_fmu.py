"""FMI 2.0 co-simulation FMU of the catenary (pythonfmu wrapper of models.slaves.CatenarySlave).

Parameters name a preset (or a TOML file), the dropper model and the main overrides (0, or -1 for
damping and start_position, keeps the preset's value or the position input). Inputs: pantograph position and speed along the line, contact
force. Outputs: contact wire height and velocity at the pantograph, the affine model of the next
step's height (predicted_height, compliance), and monitors. Every dropper's force goes to
``results_folder/catenary_fields.npz`` at terminate. Failures are logged and refused through the
FMI status (do_step returns fmi2Discard), never raised.
"""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from fmu_state import SlaveStateMixin

N_MONITORED = 9


class PantocatCatenary(SlaveStateMixin, Fmi2Slave):
    error_status = Fmi2Status.error
    author = "pantocat"
    description = "FEM catenary (rod, beam or spring droppers) of the pantocat simulator"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.preset = "seed-350"
        self.dropper_model = ""
        self.time_step = 0.0
        self.contact_wire_tension = 0.0
        self.messenger_wire_tension = 0.0
        self.spring_stiffness = 0.0
        self.rayleigh_alpha = -1.0
        self.rayleigh_beta = -1.0
        self.start_position = -1.0
        self.monitor_span = 3
        self.static_start = True
        self.results_folder = ""
        self.position = 0.0
        self.speed = 0.0
        self.contact_force = 0.0
        self._slave = None
        self._failed = None
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        for name in ("preset", "dropper_model", "results_folder"):
            self.register_variable(String(name, **par))
        for name in ("time_step", "contact_wire_tension", "messenger_wire_tension", "spring_stiffness",
                     "rayleigh_alpha", "rayleigh_beta", "start_position"):
            self.register_variable(Real(name, **par))
        self.register_variable(Integer("monitor_span", **par))
        self.register_variable(Boolean("static_start", **par))
        for name in ("position", "speed", "contact_force"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        # outputs are computed from the slave when they are read (no setter: nothing to restore)
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        for name in ("wire_height", "wire_velocity", "predicted_height", "compliance", "uplift_nearest_support"):
            self.register_variable(Real(name, getter=lambda name=name: self._output(name), **out))
        self.register_variable(Integer("slack_droppers", variability=Fmi2Variability.discrete,
                                       getter=lambda: int(self._output("slack_droppers")), **out))
        for i in range(N_MONITORED):
            self.register_variable(Real(f"dropper_force_{i + 1}", getter=lambda i=i: self._dropper_force(i), **out))

    # ---- helpers --------------------------------------------------------------------------------
    def _output(self, name):
        if self._slave is None or self._failed:
            return 0.0
        try:
            return getattr(self._slave, name)
        except Exception as err:                      # never raise into the FMI layer
            self.log(f"could not compute {name}: {err}", Fmi2Status.error)
            return float("nan")

    def _dropper_force(self, i):
        if self._slave is None or self._failed:
            return 0.0
        try:
            forces = self._slave.monitored_dropper_forces()
        except Exception as err:
            self.log(f"could not compute the dropper forces: {err}", Fmi2Status.error)
            return float("nan")
        return float(forces[i]) if i < forces.size else 0.0

    # ---- FMI callbacks --------------------------------------------------------------------------
    def exit_initialization_mode(self):
        try:
            from models.presets import load_preset
            from models.slaves import CatenarySlave
            changes = {}
            if self.dropper_model:
                changes["simulation.dropper_model"] = self.dropper_model
            for name, key in (("time_step", "simulation.time_step"),
                              ("contact_wire_tension", "catenary.contact_wire.tension"),
                              ("messenger_wire_tension", "catenary.messenger_wire.tension"),
                              ("spring_stiffness", "catenary.droppers.spring_stiffness")):
                if getattr(self, name) != 0.0:
                    changes[key] = getattr(self, name)
            for name in ("rayleigh_alpha", "rayleigh_beta"):
                if getattr(self, name) >= 0.0:
                    changes[f"catenary.damping.{name}"] = getattr(self, name)
            # start position: the parameter if set (importers that apply only parameters before
            # initialization), else the position input
            start = self.start_position if self.start_position >= 0.0 else self.position
            changes["simulation.start_position"] = start
            preset = load_preset(self.preset).replace(**changes)
            self._slave = CatenarySlave(preset, monitor_span=int(self.monitor_span))
            self._slave.initialize(start, self.speed, bool(self.static_start))
            self.contact_force = self._slave.force
        except Exception as err:   # refuse, never raise into the FMI layer
            self._fail(f"catenary initialization failed: {err}")

    def do_step(self, current_time, step_size):
        if self._failed:
            return self._refuse(f"refusing to step: {self._failed}")
        try:
            self._slave.do_step(step_size, self.position, self.speed, self.contact_force)
            return True
        except Exception as err:
            return self._refuse(f"catenary step at t = {current_time} s refused: {err}")

    def terminate(self):
        try:
            if self._slave is not None and self.results_folder:
                self._slave.write_fields(self.results_folder)
        except Exception as err:
            self.log(f"could not write the catenary fields: {err}", Fmi2Status.error)

    # ---- FMU state ------------------------------------------------------------------------------
