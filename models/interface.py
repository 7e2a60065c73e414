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

import re
from dataclasses import dataclass
from typing import Annotated, Literal, NamedTuple, get_type_hints

Causality = Literal["parameter", "input", "output"]
VariableType = Literal["Real", "Integer", "Boolean", "String", "Enumeration"]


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
    """What the built-in vehicle gives of a pantograph: its position and the car-roof motion under it."""

    position: Annotated[float, Signal("m", "pantograph position along the line")]
    base_displacement: Annotated[float, Signal("m", "car-roof vertical displacement under the pantograph")]
    base_velocity: Annotated[float, Signal("m/s", "car-roof vertical velocity under the pantograph")]


@dataclass(frozen=True)
class Variable:
    """One FMU variable: name, causality, type, unit, meaning and start value.

    display_unit: the unit a tool shows it in (one of the unit's :data:`UNIT_DEFINITIONS` display
    units); declared_type: the enumeration of an ``Enumeration`` (:data:`ENUMERATIONS`);
    preset_path: for a *typed case parameter*, the dotted preset parameter it sets (its start
    value 0, or the enumeration's first item, keeps the preset's own value)."""

    name: str
    causality: Causality
    type: VariableType
    unit: str
    description: str
    start: float | int | bool | str = 0.0
    display_unit: str = ""
    declared_type: str = ""
    preset_path: str = ""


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


@dataclass(frozen=True)
class UnitDefinition:
    """A unit of the FMUs' variables: its exponents of the SI base units and the display units a
    tool may offer (``display = factor · value``)."""

    name: str
    base: tuple[tuple[str, int], ...]
    display: tuple[tuple[str, float], ...] = ()


#: every unit the FMUs' Real variables have (written as the modelDescription's UnitDefinitions)
UNIT_DEFINITIONS: dict[str, UnitDefinition] = {u.name: u for u in (
    UnitDefinition("m", (("m", 1),), (("mm", 1000.0),)),
    UnitDefinition("m/s", (("m", 1), ("s", -1)), (("km/h", 3.6),)),
    UnitDefinition("N", (("kg", 1), ("m", 1), ("s", -2)), (("kN", 0.001),)),
    UnitDefinition("m/N", (("kg", -1), ("s", 2)), (("mm/N", 1000.0),)),
    UnitDefinition("N/m", (("kg", 1), ("s", -2)), (("kN/m", 0.001),)),
    UnitDefinition("s", (("s", 1),)),
)}

#: the dropper models (:data:`models.catenary.droppers.DROPPER_MODELS`, in that order)
DROPPER_MODEL_NAMES = ("rod", "beam", "spring")
#: the enumerations of Enumeration variables: item names, valued 0, 1, ... (item 0: the preset's)
ENUMERATIONS: dict[str, tuple[tuple[str, str], ...]] = {
    "DropperModel": (("preset", "the preset's `simulation.dropper_model`"),
                     ("rod", "rod elements (tension only)"), ("beam", "Euler beam elements (tension only)"),
                     ("spring", "bilinear springs")),
}


def record_names(record: type) -> list[str]:
    """The field names of an exchange record, in order (the FMU variable names)."""
    return list(record._fields)  # type: ignore[attr-defined]


def signals(record: type) -> dict[str, Signal]:
    """Field name -> :class:`Signal` of an exchange record, in order."""
    hints = get_type_hints(record, include_extras=True)
    return {name: hints[name].__metadata__[0] for name in record_names(record)}


def _from_record(record: type, causality: Causality) -> tuple[Variable, ...]:
    return tuple(Variable(name, causality, "Real", sig.unit, sig.description,
                          display_unit="km/h" if name == "speed" else "")
                 for name, sig in signals(record).items())


def _parameter(name: str, type_: VariableType, unit: str, description: str,
               start: float | int | bool | str, **extra: str) -> Variable:
    return Variable(name, "parameter", type_, unit, description, start, **extra)


def _typed(name: str, type_: VariableType, unit: str, description: str, path: str, *,
           display_unit: str = "", declared_type: str = "") -> Variable:
    """A typed case parameter setting the preset's ``path`` (0: the preset's own value)."""
    keep = "`preset`: the preset's" if declared_type else "0: the preset's"
    return Variable(name, "parameter", type_, unit, f"{description} (`{path}`; {keep})",
                    0 if type_ in ("Integer", "Enumeration") else 0.0,
                    display_unit=display_unit, declared_type=declared_type, preset_path=path)


#: the typed case parameters a tool user changes in a block dialog, applied after ``preset`` and
#: ``overrides`` and validated like an override (the catenary's; the pantograph has its uplift)
_CASE = (
    _typed("dropper_model", "Enumeration", "", "dropper model", "simulation.dropper_model",
           declared_type="DropperModel"),
    _typed("contact_wire_tension", "Real", "N", "contact wire tension", "catenary.contact_wire.tension",
           display_unit="kN"),
    _typed("messenger_wire_tension", "Real", "N", "messenger wire tension", "catenary.messenger_wire.tension",
           display_unit="kN"),
    _typed("spacing", "Real", "m", "distance between consecutive pantographs", "train.spacing"),
)
_STATIC_UPLIFT = "static uplift force of the pantograph"


#: the file of a case FMU's resources holding its parameters' start values (name -> value, JSON)
CASE_FILE = "case.json"
#: droppers of the monitored span given as outputs (0 beyond the span's count)
N_MONITORED = 9
#: contact ports of the catenary FMU, one per pantograph (FMI 2.0 has no arrays): port 1 has the
#: plain names (``position``, ``contact_force``, ``wire_height``, ...), port k > 1 the suffix ``_k``
CONTACT_PORTS = 4
#: what a contact port takes at each communication point (the speed is the train's, one for all)
PORT_INPUTS = ("position", "contact_force")
#: the pantograph's physical parameters of the catenary's static start, per port
HEAD_PARAMETERS = ("head_free_height", "head_compliance", "contact_stiffness")


def port_name(name: str, port: int) -> str:
    """The variable ``name`` of contact port ``port`` (0-based: 0 is port 1, the leading pantograph)."""
    return name if port == 0 else f"{name}_{port + 1}"


def instance_name(unit: str, index: int) -> str:
    """The name of pantograph ``index``'s instance of ``unit`` in a system (0-based: ``pantograph``,
    ``pantograph_2``, ...)."""
    return port_name(unit, index)


def _overrides(example: str) -> str:
    return (f"`name = value` TOML lines changing the preset by dotted name, e.g. `{example}`; unknown names "
            "are refused")


def _ported(variables: tuple[Variable, ...]) -> tuple[Variable, ...]:
    """``variables`` for port 1, then again for every further port (names suffixed, meaning marked)."""
    out = list(variables)
    for port in range(1, CONTACT_PORTS):
        out += [Variable(port_name(v.name, port), v.causality, v.type, v.unit,
                         f"{v.description} (contact port {port + 1})", v.start) for v in variables]
    return tuple(out)


_HEAD = (
    _parameter("head_free_height", "Real", "m",
               "static head height with no contact force, above the contact wire's support height", 0.0),
    _parameter("head_compliance", "Real", "m/N", "static drop of the head per newton of contact force", 0.0),
    _parameter("contact_stiffness", "Real", "N/m", "penalty stiffness k_n of the contact", 0.0),
)
_CATENARY_PORT_INPUTS = tuple(v for v in _from_record(CatenaryInputs, "input") if v.name in PORT_INPUTS)

CATENARY = Unit("catenary", "PantocatCatenary",
                "FEM catenary (rod, beam or spring droppers) of the pantocat simulator", (
    _parameter("preset", "String", "–", "shipped preset name, path of a TOML preset, or its TOML text; "
               "the leading pantograph starts at its `simulation.start_position`, the others its `train` "
               "offsets behind it, from where the `position` inputs must follow on", "seed-350"),
    _parameter("overrides", "String", "–", _overrides('simulation.dropper_model = "beam"'), ""),
    *_CASE,
    _typed("static_uplift", "Real", "N", f"{_STATIC_UPLIFT}s, for the static start from the preset's heads",
           "pantograph.static_uplift"),
    _parameter("pantographs", "Integer", "–",
               f"contact ports used, 1–{CONTACT_PORTS}, one per pantograph, spaced by the preset's "
               "`train.spacing` (0: the preset's `train.pantographs`)", 0),
    _parameter("static_start", "Boolean", "–",
               "start in static equilibrium pressed by the pantograph heads described by the next three "
               "parameters of each port (all three 0: the preset's pantograph at the `speed` input; else "
               "unloaded)", False),
    *_ported(_HEAD),
    _parameter("monitor_span", "Integer", "–", "span whose droppers are output (1-based)", 3),
    _parameter("results_folder", "String", "–",
               "where `catenary_fields.npz` (every dropper force, support uplift and load, every internal "
               "step) is written at terminate (empty: not written)", ""),
    *_ported(_CATENARY_PORT_INPUTS)[:len(PORT_INPUTS)],
    *(v for v in _from_record(CatenaryInputs, "input") if v.name not in PORT_INPUTS),
    *_ported(_CATENARY_PORT_INPUTS)[len(PORT_INPUTS):],
    *_ported(_from_record(WireSignals, "output")),
    Variable("slack_droppers", "output", "Integer", "–", "number of slack droppers"),
    Variable("uplift_nearest_support", "output", "Real", "m",
             "contact wire rise at the registration point nearest the leading pantograph"),
    *(Variable(f"dropper_force_{i + 1}", "output", "Real", "N",
               f"force of dropper {i + 1} of the monitored span (0 beyond its count)") for i in range(N_MONITORED)),
))

PANTOGRAPH = Unit("pantograph", "PantocatPantograph",
                  "Lumped-mass pantograph with penalty contact of the pantocat simulator", (
    _parameter("preset", "String", "–", "shipped preset name, path of a TOML preset, or its TOML text "
               "(its pantograph table and time step are used)", "seed-350"),
    _parameter("overrides", "String", "–", _overrides("pantograph.static_uplift = 90.0"), ""),
    _parameter("index", "Integer", "–",
               "which pantograph of the preset's train this is (1: the leading one, its `[pantograph]` table; "
               "k > 1: its `train.trailing` table, or `[pantograph]` when the train has none)", 1),
    _typed("static_uplift", "Real", "N", f"{_STATIC_UPLIFT}, of this pantograph's table", "pantograph.static_uplift"),
    _parameter("use_start_wire_height", "Boolean", "–",
               "start against `start_wire_height` (else against the `wire_height` input)", False),
    _parameter("start_wire_height", "Real", "m", "wire height to start against", 0.0),
    *_from_record(PantographInputs, "input"),
    *_from_record(HeadSignals, "output"),
))

VEHICLE = Unit("vehicle", "PantocatVehicle",
               "Constant-speed vehicle: each pantograph's position along the line and the car-roof motion under it", (
    _parameter("start_position", "Real", "m", "leading pantograph's position at the experiment's start time", 0.0),
    _parameter("speed", "Real", "m/s", "constant speed", 0.0, display_unit="km/h"),
    _parameter("pantographs", "Integer", "–", f"pantographs, 1–{CONTACT_PORTS}", 1),
    *(_parameter(f"offset_{k + 1}", "Real", "m", f"pantograph {k + 1}'s distance behind the leading one", 0.0)
      for k in range(1, CONTACT_PORTS)),
    _parameter("roof_motion", "String", "–",
               "car-roof vertical displacement: path of a CSV (`time_s` and one displacement column in m per "
               "pantograph, or one for all), or its text; empty: none", ""),
    *_ported(_from_record(VehicleOutputs, "output")),
))

UNITS = (CATENARY, PANTOGRAPH, VEHICLE)


def _port_of(name: str, port: int) -> str | None:
    """The plain name of variable ``name`` if it belongs to contact port ``port`` (0-based), else None."""
    suffixed = re.fullmatch(r"(.+)_([2-9])", name)
    if port == 0:
        return None if suffixed else name
    return suffixed.group(1) if suffixed and int(suffixed.group(2)) == port + 1 else None


def connections(pantographs: int = 1) -> list[tuple[str, str, str, str]]:
    """(from instance, output, to instance, input) of a system of one catenary, one vehicle and
    ``pantographs`` pantograph instances (:func:`instance_name`): every pantograph wired to its own
    contact port of the catenary and its own outputs of the vehicle. The speeds are not connected
    (the master and the SSP set them to the train's speed)."""
    out = []
    pan_in, cat_in = PANTOGRAPH.names("input"), CATENARY.names("input")
    for k in range(pantographs):
        pan = instance_name("pantograph", k)
        for var in CATENARY.of("output"):
            wire = _port_of(var.name, k)
            if wire is not None and wire in pan_in:
                out.append(("catenary", var.name, pan, wire))
        for var in PANTOGRAPH.of("output"):
            if port_name(var.name, k) in cat_in:
                out.append((pan, var.name, "catenary", port_name(var.name, k)))
        for var in VEHICLE.of("output"):
            base = _port_of(var.name, k)
            if base is not None and base in pan_in:
                out.append(("vehicle", var.name, pan, base))
            if base is not None and var.name in cat_in:
                out.append(("vehicle", var.name, "catenary", var.name))
    return out


def markdown_table(unit: Unit) -> str:
    """The README's variable table of ``unit`` (the monitored droppers and the contact ports 2–4 of a
    variable on one row)."""
    rows = ["| variable | causality | type | unit | meaning |", "|---|---|---|---|---|"]
    monitored = [v for v in unit.variables if v.name.startswith("dropper_force_")]
    names = set(unit.names("input") + unit.names("output") + unit.names("parameter"))
    for v in unit.variables:
        if v in monitored[1:]:
            continue
        base = re.fullmatch(r"(.+)_([2-9])", v.name)
        if base and base.group(1) in names and v not in monitored:
            continue                                          # a further port, on the first port's row
        name = f"`{v.name}`"
        meaning = v.description
        if v is (monitored[0] if monitored else None):
            name = f"`dropper_force_1` … `dropper_force_{len(monitored)}`"
            meaning = "forces of the droppers of the monitored span (0 beyond its count)"
        elif f"{v.name}_2" in names:
            last = max(int(n.rsplit("_", 1)[1]) for n in names if re.fullmatch(rf"{v.name}_[2-9]", n))
            name = f"`{v.name}`, `{v.name}_2` … `{v.name}_{last}`"
            meaning = f"{meaning} (port 1: the leading pantograph; `_k`: pantograph k)"
        rows.append(f"| {name} | {v.causality} | {v.type} | {v.unit} | {meaning} |")
    return "\n".join(rows)
