"""FMI 2.0 co-simulation FMU of the catenary (pythonfmu wrapper of
models.coupling.slaves.CatenarySlave); its variables are declared in models.interface.CATENARY.

Parameters: a preset (or TOML file) and ``overrides`` (``name = value`` TOML lines by dotted name);
the static start against the pantograph head given by three parameters; the monitored span; the
folder where every dropper's force is written at terminate. Failures are logged and refused through
the FMI status (do_step returns fmi2Discard), never raised.
"""
from pythonfmu import DefaultExperiment, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from fmu_common import SlaveStateMixin, register_unit
from models.interface import CATENARY, N_MONITORED
from models.presets import load_preset

_DEFAULT = load_preset(str(CATENARY["preset"].start))


class PantocatCatenary(SlaveStateMixin, Fmi2Slave):
    error_status = Fmi2Status.error
    author = "pantocat"
    description = CATENARY.description
    #: the default preset's step and duration, for hosts that take the step from the FMU
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=_DEFAULT.duration,
                                           step_size=_DEFAULT.simulation.time_step)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._slave = None
        self._failed = None
        self._terminated = False
        getters = {name: (lambda name=name: self._output(name)) for name in CATENARY.names("output")}
        getters["slack_droppers"] = lambda: int(self._output("slack_droppers"))
        for i in range(N_MONITORED):
            getters[f"dropper_force_{i + 1}"] = lambda i=i: self._dropper_force(i)
        register_unit(self, CATENARY, getters)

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
            from models.coupling.slaves import CatenarySlave
            from models.coupling.start import StaticHead
            from models.interface import CatenaryInputs
            from models.presets import load_preset
            preset = load_preset(self.preset).with_overrides(self.overrides)
            head = (StaticHead(self.head_free_height, self.head_compliance, self.contact_stiffness)
                    if self.static_start else None)
            self._slave = CatenarySlave(preset, monitor_span=int(self.monitor_span))
            self._slave.initialize(position=preset.simulation.start_position, speed=self.speed, head=head)
            self.contact_force = self._slave.force
            self._inputs = CatenaryInputs
        except Exception as err:   # refuse, never raise into the FMI layer
            self._fail(f"catenary initialization failed: {err}")

    def do_step(self, current_time, step_size):
        if self._failed:
            return self._refuse(f"refusing to step: {self._failed}")
        wrong = self._check_step(current_time, step_size)
        if wrong:
            return self._refuse(f"refusing to step: {wrong}")
        try:
            self._slave.do_step(step_size, self._inputs(self.position, self.speed, self.contact_force))
            return True
        except Exception as err:
            return self._refuse(f"catenary step at t = {current_time} s refused: {err}")

    def terminate(self):
        super().terminate()
        try:
            if self._slave is not None and self.results_folder:
                self._slave.write_fields(self.results_folder)
        except Exception as err:
            self.log(f"could not write the catenary fields: {err}", Fmi2Status.error)
