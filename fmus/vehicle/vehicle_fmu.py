"""FMI 2.0 co-simulation FMU of a vehicle at constant speed: each pantograph's position along the
line and the car-roof vertical motion under it (from a recorded CSV, or none), for importers that
have no vehicle model of their own (the SSP export uses it); its variables are declared in
models.interface.VEHICLE. The outputs are computed when read, from the parameters and the time of
the communication point measured from the experiment's start time (the end of the last step, 0
before the first: the leading pantograph is at ``start_position`` at the start time, and the roof
motion's time 0 is the start time): an importer that reads them during initialization, before this
FMU's own initialization ends, gets the right start values. The parameters are checked at
initialization like a preset's (a speed from 0 to the presets' highest, a position on a plausible
line, offsets from 0 to the presets' widest spacing per gap)."""
import math

from pythonfmu import DefaultExperiment, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from fmu_common import ExperimentMixin, StateBytesMixin, reach_resources, register_unit
from models.interface import CONTACT_PORTS, VEHICLE, port_name

#: the farthest plausible position along a line, m: farther than any line the catenary models
MAX_POSITION = 100_000.0


class PantocatVehicle(StateBytesMixin, ExperimentMixin, Fmi2Slave):
    error_status = Fmi2Status.error
    author = "pantocat"
    description = VEHICLE.description
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=8.0, step_size=1e-3)
    state_extras = ("_time", "_failed")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._roof = None
        self._roof_key = None
        self._failed = None
        self._time = 0.0
        getters = {}
        for port in range(CONTACT_PORTS):
            getters[port_name("position", port)] = lambda port=port: self._position(port)
            getters[port_name("base_displacement", port)] = lambda port=port: self._base(port)[0]
            getters[port_name("base_velocity", port)] = lambda port=port: self._base(port)[1]
        register_unit(self, VEHICLE, getters)

    def _offset(self, port):
        return 0.0 if port == 0 else getattr(self, f"offset_{port + 1}")

    def _position(self, port):
        if port >= int(self.pantographs):
            return 0.0
        return self.start_position - self._offset(port) + self.speed * self._time

    def _roof_motion(self):
        """The roof motion of the ``roof_motion`` parameter (read once per value), or None."""
        if not self.roof_motion:
            return None
        key = (self.roof_motion, int(self.pantographs))
        if key != self._roof_key:
            from models.train import load_roof_motion
            self._roof, self._roof_key = load_roof_motion(self.roof_motion, int(self.pantographs)), key
        return self._roof

    def _base(self, port):
        if port >= int(self.pantographs) or self._failed:
            return 0.0, 0.0
        try:
            roof = self._roof_motion()
        except Exception as err:
            self.log(f"could not read the roof motion: {err}", Fmi2Status.error)
            return math.nan, math.nan
        return (0.0, 0.0) if roof is None else tuple(roof.base(self._time, port))

    def _check_parameters(self):
        """Raise ParameterError naming the first parameter out of its range (see the module)."""
        from models.params import check_non_negative, check_plausible
        from models.presets.preset import MAX_SPEED_KMH
        from models.train import MAX_SPACING
        check_non_negative("start_position", self.start_position)
        check_plausible("start_position", self.start_position, 0.0, MAX_POSITION, "m")
        check_non_negative("speed", self.speed)
        check_plausible("speed", self.speed, 0.0, MAX_SPEED_KMH / 3.6, f"m/s ({MAX_SPEED_KMH:g} km/h)")
        for k in range(1, CONTACT_PORTS):
            name = f"offset_{k + 1}"
            check_non_negative(name, self._offset(k))
            check_plausible(name, self._offset(k), 0.0, k * MAX_SPACING, "m")

    def exit_initialization_mode(self):
        reach_resources(self.resources)
        try:
            count = int(self.pantographs)
            if not 1 <= count <= CONTACT_PORTS:
                raise ValueError(f"pantographs = {count}: must lie in [1, {CONTACT_PORTS}]")
            self._check_parameters()
            self._roof_motion()
            self._time = 0.0
        except Exception as err:
            self._failed = f"vehicle initialization failed: {err}"
            self.log(self._failed, Fmi2Status.error)
            return False

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["_time"], state["_failed"] = self._time, self._failed     # the outputs follow from them
        return state

    def _set_fmu_state(self, state):
        if self._refused(state):
            return False
        state = dict(state)
        self._time = state.pop("_time", self._time)
        self._failed = state.pop("_failed", self._failed)
        super()._set_fmu_state(state)

    def do_step(self, current_time, step_size):
        if self._failed:
            self.log(f"refusing to step: {self._failed}", Fmi2Status.error)
            return False
        self._time = self._elapsed(current_time) + step_size
        return True
