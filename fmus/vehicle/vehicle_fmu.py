"""FMI 2.0 co-simulation FMU of a vehicle at constant speed: the pantograph's position along the
line, for importers that have no vehicle model of their own (the SSP export uses it)."""
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class PantocatVehicle(Fmi2Slave):
    author = "pantocat"
    description = "Constant-speed vehicle: pantograph position along the line"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.start_position = 0.0
        self.speed = 0.0
        self.position = 0.0
        self.base_displacement = 0.0
        self.base_velocity = 0.0
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
        self.register_variable(Real("start_position", **par))
        self.register_variable(Real("speed", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        out = dict(causality=Fmi2Causality.output, initial=Fmi2Initial.exact)
        for name in ("position", "base_displacement", "base_velocity"):
            self.register_variable(Real(name, **out))

    def exit_initialization_mode(self):
        self.position = self.start_position

    def do_step(self, current_time, step_size):
        self.position = self.start_position + self.speed * (current_time + step_size)
        return True
