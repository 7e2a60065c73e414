"""FMI 2.0 co-simulation FMU of a vehicle at constant speed: each pantograph's position along the
line and the car-roof vertical motion under it (from a recorded CSV, or none), for importers that
have no vehicle model of their own (the SSP export uses it); its variables are declared in
models.interface.VEHICLE. The outputs hold at the communication point, the end of the last step."""
import math

from pythonfmu import DefaultExperiment, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from fmu_common import register_unit
from models.interface import CONTACT_PORTS, VEHICLE, port_name


class PantocatVehicle(Fmi2Slave):
    author = "pantocat"
    description = VEHICLE.description
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=8.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._roof = None
        self._failed = None
        register_unit(self, VEHICLE)

    def _offsets(self):
        return [0.0] + [getattr(self, f"offset_{k + 1}") for k in range(1, CONTACT_PORTS)]

    def _set_outputs(self, t):
        for port, offset in enumerate(self._offsets()):
            used = port < int(self.pantographs)
            setattr(self, port_name("position", port), self.start_position - offset + self.speed * t if used else 0.0)
            base = self._roof.base(t, port) if used and self._roof is not None else (0.0, 0.0)
            setattr(self, port_name("base_displacement", port), base[0])
            setattr(self, port_name("base_velocity", port), base[1])

    def exit_initialization_mode(self):
        try:
            count = int(self.pantographs)
            if not 1 <= count <= CONTACT_PORTS:
                raise ValueError(f"pantographs = {count}: must lie in [1, {CONTACT_PORTS}]")
            values = [self.start_position, self.speed, *self._offsets()]
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"start_position, speed and offsets must be finite, got {values}")
            if self.roof_motion:
                from models.train import load_roof_motion
                self._roof = load_roof_motion(self.roof_motion, count)
            self._set_outputs(0.0)
        except Exception as err:
            self._failed = f"vehicle initialization failed: {err}"
            self.log(self._failed, Fmi2Status.error)
            return False

    def do_step(self, current_time, step_size):
        if self._failed:
            self.log(f"refusing to step: {self._failed}", Fmi2Status.error)
            return False
        try:
            self._set_outputs(current_time + step_size)
            return True
        except Exception as err:
            self.log(f"vehicle step at t = {current_time} s refused: {err}", Fmi2Status.error)
            return False
