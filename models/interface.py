"""The co-simulation interface: the one declaration of what each unit exchanges (pure data).

Three units take part in a run: the **catenary** (FE model of the wires and droppers), the
**pantograph** (lumped-mass chain with the penalty contact) and a **vehicle** (the pantograph's
position along the line, and the car-roof motion). Each exchange is an immutable record (a named
tuple: they are made at every exchange) whose field names are the FMU variable names
(:class:`CatenaryInputs`, :class:`WireSignals`, :class:`PantographInputs`, :class:`HeadSignals`);
the fields' annotations carry unit and meaning (:class:`Signal`).
:data:`UNITS` adds the parameters and the monitoring outputs of each FMU.

Everything that names a co-simulation variable is generated from here: the FMU variable
registration (``fmus/``), the master's ports (:mod:`master.cosim`), the SSP connectors and
connections (:mod:`master.ssp`) and the variable tables of the README (a test compares them).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal, NamedTuple, get_type_hints

Causality = Literal["parameter", "input", "output"]
VariableType = Literal["Real", "Integer", "Boolean", "String"]


@dataclass(frozen=True)
class Signal:
    """Unit and meaning of an exchanged Real signal: the annotation of a record field,
    ``Annotated[float, Signal(unit, description)]``."""

    unit: str
    description: str


class CatenaryInputs(NamedTuple):
    """What the catenary takes at each communication point (held over the step)."""

    position: Annotated[float, Signal("m", "pantograph position along the line at the start of the step")]
    speed: Annotated[float, Signal("m/s", "pantograph speed along the line")]
    contact_force: Annotated[float, Signal("N", "upward contact force on the contact wire, held over the step")]


class WireSignals(NamedTuple):
    """What the catenary gives at each communication point: the contact wire at the pantograph and
    the affine model of its height at the end of the next step,
    ``height(t + h) = predicted_height + wire_compliance · F`` (for an exchange of one internal step;
explicit coupling: the height extrapolated, compliance 0)."""

    wire_height: Annotated[float, Signal("m", "contact wire height at the pantograph, above its support height")]
    wire_velocity: Annotated[float, Signal("m/s", "vertical velocity of the contact wire at the pantograph")]
    predicted_height: Annotated[float, Signal("m", "next-step wire height with no contact force")]
    wire_compliance: Annotated[float, Signal("m/N", "next-step rise of the wire per newton of contact force")]

    def explicit(self, h: float) -> WireSignals:
        """The same wire as plain explicit coupling over an exchange of ``h`` s: the height
        extrapolated with the velocity, no compliance."""
        return WireSignals(self.wire_height, self.wire_velocity, self.wire_height + self.wire_velocity * h, 0.0)


class BaseMotion(NamedTuple):
    """Vertical motion of the car roof under the pantograph."""

    base_displacement: Annotated[float, Signal("m", "car-roof vertical displacement")]
    base_velocity: Annotated[float, Signal("m/s", "car-roof vertical velocity")]


class PantographInputs(NamedTuple):
    """What the pantograph takes at each communication point."""

    wire_height: Annotated[float, Signal("m", "from the catenary")]
    wire_velocity: Annotated[float, Signal("m/s", "from the catenary")]
    predicted_height: Annotated[float, Signal("m", "from the catenary (affine next-step model; in explicit coupling "
                                                   "the wire height extrapolated over the exchange)")]
    wire_compliance: Annotated[float, Signal("m/N", "from the catenary (0 where the wire is held, and in "
                                                    "explicit coupling)")]
    base_displacement: Annotated[float, Signal("m", "car-roof vertical displacement")]
    base_velocity: Annotated[float, Signal("m/s", "car-roof vertical velocity")]
    speed: Annotated[float, Signal("m/s", "train speed (aerodynamic uplift)")]

    @classmethod
    def of(cls, wire: WireSignals, base: BaseMotion, speed: float) -> PantographInputs:
        return cls(wire.wire_height, wire.wire_velocity, wire.predicted_height, wire.wire_compliance,
                   base.base_displacement, base.base_velocity, speed)


class HeadSignals(NamedTuple):
    """What the pantograph gives at each communication point."""

    contact_force: Annotated[float, Signal("N", "penalty contact force at the end of the step")]
    head_height: Annotated[float, Signal("m", "head height above the contact wire's support height")]


class VehicleOutputs(NamedTuple):
    """What the built-in vehicle gives: the pantograph position and the (zero) car-roof motion."""

    position: Annotated[float, Signal("m", "pantograph position along the line")]
    base_displacement: Annotated[float, Signal("m", "car-roof vertical displacement (zero)")]
    base_velocity: Annotated[float, Signal("m/s", "car-roof vertical velocity (zero)")]


@dataclass(frozen=True)
class Variable:
    """One FMU variable: name, causality, type, unit, meaning and start value."""

    name: str
    causality: Causality
    type: VariableType
    unit: str
    description: str
    start: float | int | bool | str = 0.0


@dataclass(frozen=True)
class Unit:
    """One co-simulation unit: its FMU model identifier and its variables in registration order."""

    name: str
    model_identifier: str
    description: str
    variables: tuple[Variable, ...]

    def of(self, causality: Causality) -> tuple[Variable, ...]:
        return tuple(v for v in self.variables if v.causality == causality)

    def names(self, causality: Causality) -> list[str]:
        return [v.name for v in self.of(causality)]

    def __getitem__(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(f"{self.model_identifier} has no variable {name!r}")


def record_names(record: type) -> list[str]:
    """The field names of an exchange record, in order (the FMU variable names)."""
    return list(record._fields)  # type: ignore[attr-defined]


def signals(record: type) -> dict[str, Signal]:
    """Field name -> :class:`Signal` of an exchange record, in order."""
    hints = get_type_hints(record, include_extras=True)
    return {name: hints[name].__metadata__[0] for name in record_names(record)}


def _from_record(record: type, causality: Causality) -> tuple[Variable, ...]:
    return tuple(Variable(name, causality, "Real", sig.unit, sig.description) for name, sig in signals(record).items())


def _parameter(name: str, type_: VariableType, unit: str, description: str,
               start: float | int | bool | str) -> Variable:
    return Variable(name, "parameter", type_, unit, description, start)


#: droppers of the monitored span given as outputs (0 beyond the span's count)
N_MONITORED = 9

def _overrides(example: str) -> str:
    return (f"`name = value` TOML lines changing the preset by dotted name, e.g. `{example}`; unknown names "
            "are refused")

CATENARY = Unit("catenary", "PantocatCatenary",
                "FEM catenary (rod, beam or spring droppers) of the pantocat simulator", (
    _parameter("preset", "String", "–", "shipped preset name, path of a TOML preset, or its TOML text; "
               "the pantograph starts at its `simulation.start_position`, from where the `position` "
               "input must follow on", "seed-350"),
    _parameter("overrides", "String", "–", _overrides('simulation.dropper_model = "beam"'), ""),
    _parameter("static_start", "Boolean", "–",
               "start in static equilibrium pressed by the pantograph head described by the next three "
               "parameters (else unloaded)", False),
    _parameter("head_free_height", "Real", "m",
               "static head height with no contact force, above the contact wire's support height", 0.0),
    _parameter("head_compliance", "Real", "m/N", "static drop of the head per newton of contact force", 0.0),
    _parameter("contact_stiffness", "Real", "N/m", "penalty stiffness k_n of the contact", 0.0),
    _parameter("monitor_span", "Integer", "–", "span whose droppers are output (1-based)", 3),
    _parameter("results_folder", "String", "–",
               "where `catenary_fields.npz` (every dropper force, support uplift and load, every internal "
               "step) is written at terminate (empty: not written)", ""),
    *_from_record(CatenaryInputs, "input"),
    *_from_record(WireSignals, "output"),
    Variable("slack_droppers", "output", "Integer", "–", "number of slack droppers"),
    Variable("uplift_nearest_support", "output", "Real", "m", "contact wire rise at the nearest registration point"),
    *(Variable(f"dropper_force_{i + 1}", "output", "Real", "N",
               f"force of dropper {i + 1} of the monitored span (0 beyond its count)") for i in range(N_MONITORED)),
))

PANTOGRAPH = Unit("pantograph", "PantocatPantograph",
                  "Lumped-mass pantograph with penalty contact of the pantocat simulator", (
    _parameter("preset", "String", "–", "shipped preset name, path of a TOML preset, or its TOML text "
               "(its `[pantograph]` table and time step are used)", "seed-350"),
    _parameter("overrides", "String", "–", _overrides("pantograph.static_uplift = 90.0"), ""),
    _parameter("use_start_wire_height", "Boolean", "–",
               "start against `start_wire_height` (else against the `wire_height` input)", False),
    _parameter("start_wire_height", "Real", "m", "wire height to start against", 0.0),
    *_from_record(PantographInputs, "input"),
    *_from_record(HeadSignals, "output"),
))

VEHICLE = Unit("vehicle", "PantocatVehicle", "Constant-speed vehicle: pantograph position along the line", (
    _parameter("start_position", "Real", "m", "pantograph position at time 0", 0.0),
    _parameter("speed", "Real", "m/s", "constant speed", 0.0),
    *_from_record(VehicleOutputs, "output"),
))

UNITS = (CATENARY, PANTOGRAPH, VEHICLE)


def connections() -> list[tuple[str, str, str, str]]:
    """(from unit, output, to unit, input): every output wired to the inputs of the same name."""
    out = []
    for src in UNITS:
        for var in src.of("output"):
            for dst in UNITS:
                if dst is not src and var.name in dst.names("input"):
                    out.append((src.name, var.name, dst.name, var.name))
    return out


def markdown_table(unit: Unit) -> str:
    """The README's variable table of ``unit``."""
    rows = ["| variable | causality | type | unit | meaning |", "|---|---|---|---|---|"]
    monitored = [v for v in unit.variables if v.name.startswith("dropper_force_")]
    for v in unit.variables:
        if v in monitored[1:]:
            continue
        name = f"`{v.name}`"
        meaning = v.description
        if v is (monitored[0] if monitored else None):
            name = f"`dropper_force_1` … `dropper_force_{len(monitored)}`"
            meaning = "forces of the droppers of the monitored span (0 beyond its count)"
        rows.append(f"| {name} | {v.causality} | {v.type} | {v.unit} | {meaning} |")
    return "\n".join(rows)
