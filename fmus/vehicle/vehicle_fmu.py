"""FMI 2.0 co-simulation FMU of a vehicle at constant speed: the pantograph's position along the
line, for importers that have no vehicle model of their own (the SSP export uses it); its variables
are declared in models.interface.VEHICLE."""
import math

from pythonfmu import DefaultExperiment, Fmi2Slave
from pythonfmu.enums import Fmi2Status

from fmu_common import register_unit
from models.interface import VEHICLE


class PantocatVehicle(Fmi2Slave):
    author = "pantocat"
    description = VEHICLE.description
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=8.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        register_unit(self, VEHICLE)

    def exit_initialization_mode(self):
        self.position = self.start_position

    def do_step(self, current_time, step_size):
        if not (math.isfinite(self.start_position) and math.isfinite(self.speed)):
            self.log(f"refusing to step: start_position = {self.start_position!r} m, speed = {self.speed!r} m/s "
                     "must be finite", Fmi2Status.error)
            return False
        self.position = self.start_position + self.speed * (current_time + step_size)
        return True
