"""What the build writes into the FMUs' modelDescription.xml beyond pythonfmu's: the units of
every Real variable (``unit``, ``displayUnit`` and the UnitDefinitions, from
:mod:`models.interface`), the enumerations (the dropper model), and for a case FMU the case's
start values and DefaultExperiment. The result validates against the FMI 2.0 schema (a test)."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from xml.etree import ElementTree

from models.interface import ENUMERATIONS, UNIT_DEFINITIONS, Unit

#: the elements that precede UnitDefinitions in an fmiModelDescription (FMI 2.0 schema order)
_BEFORE_UNITS = ("ModelExchange", "CoSimulation")


@dataclass(frozen=True)
class Experiment:
    """A DefaultExperiment: start and stop time and the communication step, s."""

    start_time: float
    stop_time: float
    step_size: float


def _insert_after_interfaces(root: ElementTree.Element, element: ElementTree.Element, after: str = "") -> None:
    children = list(root)
    index = 0
    for i, child in enumerate(children):
        if child.tag in _BEFORE_UNITS or child.tag == after:
            index = i + 1
    root.insert(index, element)


def _variables(root: ElementTree.Element) -> dict[str, ElementTree.Element]:
    return {sv.get("name", ""): sv for sv in root.iter("ScalarVariable")}


def declare_units(root: ElementTree.Element, unit: Unit) -> None:
    """Give every Real variable of ``unit`` its unit and display unit, and every enumeration its
    type, declaring the UnitDefinitions and TypeDefinitions they use."""
    used: set[str] = set()
    enums: set[str] = set()
    variables = _variables(root)
    for v in unit.variables:
        sv = variables.get(v.name)
        if sv is None:
            raise ValueError(f"{unit.model_identifier}: the model description has no variable {v.name!r}")
        if v.type == "Real":
            real = sv.find("Real")
            if real is None or v.unit not in UNIT_DEFINITIONS:
                raise ValueError(f"{unit.model_identifier}.{v.name}: a Real variable needs one of the units "
                                 f"{', '.join(UNIT_DEFINITIONS)} (has {v.unit!r})")
            real.set("unit", v.unit)
            if v.display_unit:
                real.set("displayUnit", v.display_unit)
            used.add(v.unit)
        elif v.type == "Enumeration":
            integer = sv.find("Integer")
            if integer is None:
                raise ValueError(f"{unit.model_identifier}.{v.name}: registered as {list(sv)!r}, not Integer")
            integer.tag = "Enumeration"
            integer.set("declaredType", v.declared_type)
            enums.add(v.declared_type)
    if used:
        units = ElementTree.Element("UnitDefinitions")
        for name in sorted(used):
            definition = UNIT_DEFINITIONS[name]
            element = ElementTree.SubElement(units, "Unit", name=name)
            ElementTree.SubElement(element, "BaseUnit", {k: str(e) for k, e in definition.base})
            for display, factor in definition.display:
                ElementTree.SubElement(element, "DisplayUnit", name=display, factor=repr(factor))
        _insert_after_interfaces(root, units)
    if enums:
        types = ElementTree.Element("TypeDefinitions")
        for name in sorted(enums):
            simple = ElementTree.SubElement(types, "SimpleType", name=name)
            enumeration = ElementTree.SubElement(simple, "Enumeration")
            for value, (item, meaning) in enumerate(ENUMERATIONS[name]):
                ElementTree.SubElement(enumeration, "Item", name=item, value=str(value), description=meaning)
        _insert_after_interfaces(root, types, after="UnitDefinitions")


def _text(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def set_case(root: ElementTree.Element, starts: Mapping[str, object], experiment: Experiment) -> None:
    """A case FMU's model description: the start values ``starts`` (name -> value) and the
    DefaultExperiment of the case."""
    variables = _variables(root)
    for name, value in starts.items():
        sv = variables.get(name)
        if sv is None or len(sv) == 0:
            raise ValueError(f"the model description has no variable {name!r}")
        sv[0].set("start", _text(value))
    default = root.find("DefaultExperiment")
    if default is None:
        default = ElementTree.Element("DefaultExperiment")
        children = [c.tag for c in root]
        root.insert(children.index("ModelVariables") if "ModelVariables" in children else len(children), default)
    default.attrib.clear()
    default.set("startTime", repr(experiment.start_time))
    default.set("stopTime", repr(experiment.stop_time))
    default.set("stepSize", repr(experiment.step_size))
