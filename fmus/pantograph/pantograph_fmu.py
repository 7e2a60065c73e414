"""FMI 2.0 co-simulation FMU of the lumped-mass pantograph (pythonfmu wrapper of
models.coupling.slaves.PantographSlave); its variables are declared in models.interface.PANTOGRAPH.
The penalty contact spring lives here and is integrated with it.

Parameters: a preset (or TOML file) whose pantograph table (the ``index``-th of its train) and
time step are used,
``overrides`` (``name = value`` TOML lines by dotted name), and the wire height to start against
(``start_wire_height`` when ``use_start_wire_height``, else the input). Failures are logged and
refused, never raised. Communication points are measured from the experiment's start time.
"""
from pythonfmu import DefaultExperiment, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from fmu_common import SlaveStateMixin, reach_resources, register_unit
from models.interface import PANTOGRAPH, record_names
from models.presets import load_preset

_DEFAULT = load_preset(str(PANTOGRAPH["preset"].start))


class PantocatPantograph(SlaveStateMixin, Fmi2Slave):
    error_status = Fmi2Status.error
    author = "pantocat"
    description = PANTOGRAPH.description
    #: the default preset's step and duration, for hosts that take the step from the FMU
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=_DEFAULT.duration,
                                           step_size=_DEFAULT.simulation.time_step)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._slave = None
        self._failed = None
        self._terminated = False
        register_unit(self, PANTOGRAPH)

    def _copy_outputs(self):
        out = self._slave.outputs()
        self.contact_force, self.head_height = out.contact_force, out.head_height

    def _inputs(self):
        return self._record(self.wire_height, self.wire_velocity, self.predicted_height, self.wire_compliance,
                            self.base_displacement, self.base_velocity, self.speed)

    def exit_initialization_mode(self):
        reach_resources(self.resources)
        try:
            from models.coupling.slaves import PantographSlave
            from models.interface import BaseMotion, PantographInputs
            if record_names(PantographInputs) != PANTOGRAPH.names("input"):
                raise RuntimeError("the inputs of the pantograph FMU and of its slave differ")
            self._record = PantographInputs
            from models.coupling.case import with_static_uplift
            from models.presets import load_preset
            preset = load_preset(self.preset).with_overrides(self.overrides)
            sim = preset.simulation
            index = int(self.index)
            if not 1 <= index <= preset.train.pantographs:
                raise ValueError(f"index = {index}: the preset's train has {preset.train.pantographs} "
                                 "pantographs (set train.pantographs)")
            preset = with_static_uplift(preset, PANTOGRAPH, self.static_uplift, index)
            self._slave = PantographSlave(preset.pantographs[index - 1], time_step=sim.time_step,
                                          rho_inf=sim.rho_inf)
            wire = self.start_wire_height if self.use_start_wire_height else self.wire_height
            self._slave.start(wire_height=wire, speed=self.speed,
                              base=BaseMotion(self.base_displacement, self.base_velocity))
            self._copy_outputs()
        except Exception as err:
            self._fail(f"pantograph initialization failed: {err}")

    def do_step(self, current_time, step_size):
        if self._failed:
            return self._refuse(f"refusing to step: {self._failed}")
        wrong = self._check_step(current_time, step_size)
        if wrong:
            return self._refuse(f"refusing to step: {wrong}")
        steps = self._whole_steps(current_time, step_size)
        if steps is None:
            return int(self.error_status)
        if steps == 0:                # the round-off of a host's accumulated time: nothing to do
            return True
        try:
            self._slave.do_step(steps * self._slave.dt, self._inputs())
            self._copy_outputs()
            return True
        except Exception as err:
            return self._refuse(f"pantograph step at t = {current_time} s refused: {err}")
