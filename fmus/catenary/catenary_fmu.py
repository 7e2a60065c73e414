"""FMI 2.0 co-simulation FMU of the catenary (pythonfmu wrapper of
models.coupling.slaves.CatenarySlave); its variables are declared in models.interface.CATENARY.

Parameters: a preset (or TOML file) and ``overrides`` (``name = value`` TOML lines by dotted name);
the number of contact ports used (one per pantograph: port 1 has the plain variable names, port k
the suffix ``_k``); the static start against each pantograph's head, given by three parameters per
port; the monitored span; the folder where every dropper's force is written at terminate. Failures
are logged and refused through the FMI status (do_step returns fmi2Discard), never raised.

The inputs of a contact port that is not used (``pantographs`` says how many are) take only their
start value: another one set once initialized is refused by the setter (fmi2Error), and one set
before is refused at ``fmi2ExitInitializationMode``, when the count is known. Communication points
are measured from the experiment's start time."""
import warnings

from pythonfmu import DefaultExperiment, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from fmu_common import SlaveStateMixin, reach_resources, register_unit
from models.interface import CATENARY, CONTACT_PORTS, HEAD_PARAMETERS, N_MONITORED, PORT_INPUTS, WireSignals, port_name
from models.presets import load_preset

_DEFAULT = load_preset(str(CATENARY["preset"].start))
WIRE_FIELDS = WireSignals._fields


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
        self._count = 0
        getters = {}
        for port in range(CONTACT_PORTS):
            for field in WIRE_FIELDS:
                getters[port_name(field, port)] = lambda port=port, field=field: self._wire(port, field)
        getters["slack_droppers"] = lambda: int(self._output("slack_droppers"))
        getters["uplift_nearest_support"] = lambda: self._output("uplift_nearest_support")
        for i in range(N_MONITORED):
            getters[f"dropper_force_{i + 1}"] = lambda i=i: self._dropper_force(i)
        setters = {port_name(name, port): lambda value, name=name, port=port: self._set_port_input(name, port, value)
                   for port in range(1, CONTACT_PORTS) for name in PORT_INPUTS}
        register_unit(self, CATENARY, getters, setters)

    # ---- contact ports --------------------------------------------------------------------------
    def _ports_used(self):
        """How many contact ports are used, and why (for messages)."""
        given = int(self.pantographs)
        why = f"pantographs = {given}" if given else f"pantographs = 0: the preset's train.pantographs = {self._count}"
        return f"this catenary uses {self._count} of its {CONTACT_PORTS} contact ports ({why})"

    def _unused_input(self, name, port, value):
        """Whether ``value`` of input ``name`` of contact port ``port`` (0-based) is refused: a port
        not used takes only the input's start value (hosts may write it to every input)."""
        return port >= self._count and value != self._start_values.get(port_name(name, port), 0.0)

    def _set_port_input(self, name, port, value):
        """The setter of a port input: once initialized (the count known), a value on a port not used
        is refused with a logged error (fmi2Error) and not kept."""
        variable = port_name(name, port)
        if self._slave is not None and self._unused_input(name, port, value):
            self.log(f"{variable} = {value!r} refused: contact port {port + 1} is not used; {self._ports_used()}",
                     Fmi2Status.error)
            return
        setattr(self, variable, value)

    # ---- helpers --------------------------------------------------------------------------------
    def _output(self, name):
        if self._slave is None or self._failed:
            return 0.0
        try:
            return getattr(self._slave, name)
        except Exception as err:                      # never raise into the FMI layer
            self.log(f"could not compute {name}: {err}", Fmi2Status.error)
            return float("nan")

    def _wire(self, port, field):
        """Output ``field`` of contact port ``port`` (0 for a port not used)."""
        if self._slave is None or self._failed or port >= self._count:
            return 0.0
        try:
            return getattr(self._slave.outputs()[port], field)
        except Exception as err:
            self.log(f"could not compute {port_name(field, port)}: {err}", Fmi2Status.error)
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

    def _heads(self, preset):
        """Each port's head: its three parameters, or the preset's pantograph (at the ``speed``
        input, with the ``static_uplift`` parameter) where all three are 0."""
        from models.coupling.case import preset_static_heads, with_static_uplift
        from models.coupling.start import StaticHead
        from models.params import ParameterError
        heads = []
        own = None
        for port in range(preset.train.pantographs):
            values = [getattr(self, port_name(name, port)) for name in HEAD_PARAMETERS]
            if all(v == 0 for v in values):
                if own is None:
                    given = self.speed
                    own_speed = preset.simulation.speed          # the preset's km/h where it is the input
                    speed = given * 3.6 if given > 0 and abs(given - own_speed) > 1e-12 * own_speed else None
                    own = preset_static_heads(with_static_uplift(preset, CATENARY, self.static_uplift), speed)
                heads.append(own[port])
                continue
            try:
                heads.append(StaticHead(*values))
            except ParameterError as err:
                raise ParameterError(port_name(err.field, port), err.value, err.reason) from None
        return heads

    # ---- FMI callbacks --------------------------------------------------------------------------
    def exit_initialization_mode(self):
        reach_resources(self.resources)
        try:
            from models.catenary.compiled import KernelsUnavailable
            from models.coupling.case import apply_typed, typed_parameters
            from models.coupling.slaves import CatenarySlave
            from models.interface import CatenaryInputs
            from models.presets import load_preset
            preset = load_preset(self.preset).with_overrides(self.overrides)
            preset = apply_typed(preset, CATENARY, {v.name: getattr(self, v.name) for v in typed_parameters(CATENARY)})
            count = int(self.pantographs)
            if not 0 <= count <= CONTACT_PORTS:
                raise ValueError(f"pantographs = {count}: must lie in [0, {CONTACT_PORTS}] (0: the preset's)")
            if count and count != preset.train.pantographs:
                preset = preset.replace(**{"train.pantographs": count})
            self._count = preset.train.pantographs
            unused = [f"{port_name(name, port)} = {getattr(self, port_name(name, port))!r}"
                      for port in range(self._count, CONTACT_PORTS) for name in PORT_INPUTS
                      if self._unused_input(name, port, getattr(self, port_name(name, port)))]
            if unused:
                raise ValueError(f"{', '.join(unused)} set on contact ports not used; {self._ports_used()}")
            heads = self._heads(preset) if self.static_start else None
            with warnings.catch_warnings(record=True) as caught:   # e.g. the numpy step instead of the compiled one
                warnings.simplefilter("always")
                self._slave = CatenarySlave(preset, monitor_span=int(self.monitor_span))
            for warning in caught:      # the compiled step missing is information: the numpy step is the reference
                info = issubclass(warning.category, KernelsUnavailable)
                self.log(str(warning.message), Fmi2Status.ok if info else Fmi2Status.warning)
            forces = self._slave.initialize(positions=preset.start_positions(), speed=self.speed, heads=heads)
            for port in range(self._count):
                setattr(self, port_name("contact_force", port), float(forces[port]))
            self._inputs = CatenaryInputs
        except Exception as err:   # refuse, never raise into the FMI layer
            self._fail(f"catenary initialization failed: {err}")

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
            ports = [self._inputs(getattr(self, port_name("position", port)), self.speed,
                                  getattr(self, port_name("contact_force", port))) for port in range(self._count)]
            self._slave.do_step(steps * self._slave.dt, ports)
            return True
        except Exception as err:
            return self._refuse(f"catenary step at t = {current_time} s refused: {err}")

    def terminate(self):
        super().terminate()
        reach_resources(self.resources)
        try:
            if self._slave is not None and self.results_folder:
                self._slave.write_fields(self.results_folder)
        except Exception as err:
            self.log(f"could not write the catenary fields: {err}", Fmi2Status.error)
