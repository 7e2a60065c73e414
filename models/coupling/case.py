"""The typed case parameters of the FMUs (:mod:`models.interface`: the variables with a
``preset_path``) applied to a preset: after the ``preset`` and ``overrides`` parameters, validated
like an override, an error naming the FMU variable. A value of 0 (an enumeration's item 0) keeps
the preset's own value."""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from models.coupling.start import PantographStatics, StaticHead
from models.interface import ENUMERATIONS, Unit, Variable
from models.pantograph.model import PantographModel
from models.params import ParameterError
from models.presets import Preset
from models.train import Vehicle

#: the typed parameter applied per pantograph table rather than to the preset
STATIC_UPLIFT = "static_uplift"


def typed_parameters(unit: Unit) -> tuple[Variable, ...]:
    """The typed case parameters of ``unit``, in declaration order."""
    return tuple(v for v in unit.of("parameter") if v.preset_path)


def _setting(v: Variable, value: object) -> object | None:
    """What ``value`` of the typed parameter ``v`` sets its preset path to (None: the preset's)."""
    if v.type == "Enumeration":
        items = ENUMERATIONS[v.declared_type]
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < len(items):
            raise ParameterError(v.name, value, "choose from " + ", ".join(f"{i} ({name})" for i, (name, _) in
                                                                          enumerate(items)))
        return items[value][0] if value else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
        raise ParameterError(v.name, value, "must be a number")
    return float(value) if value != 0 else None


def apply_typed(preset: Preset, unit: Unit, values: Mapping[str, object]) -> Preset:
    """``preset`` changed by the typed case parameters of ``unit`` (``values``: name -> value),
    all but the static uplift (:func:`with_static_uplift`)."""
    changes: dict[str, object] = {}
    names: dict[str, str] = {}
    for v in typed_parameters(unit):
        if v.name == STATIC_UPLIFT:
            continue
        setting = _setting(v, values[v.name])
        if setting is not None:
            changes[v.preset_path] = setting
            names[v.preset_path] = v.name
    if not changes:
        return preset
    try:
        return preset.replace(**changes)
    except ParameterError as err:
        name = names.get(err.field)
        raise (ParameterError(f"{name} ({err.field})", err.value, err.reason) if name else err) from None


def with_static_uplift(preset: Preset, unit: Unit, value: object, index: int | None = None) -> Preset:
    """``preset`` with the static uplift ``value`` (N; 0: the preset's) for pantograph ``index``
    (1-based) or, with None, for every pantograph of its train."""
    v = unit[STATIC_UPLIFT]
    if _setting(v, value) is None:
        return preset
    setting = float(value)  # type: ignore[arg-type]  # a number: _setting checked it
    try:
        if index is None or index == 1 or not preset.train.trailing:
            changed = preset.replace(**{"pantograph.static_uplift": setting})
            if index is None and preset.train.trailing:
                trailing = tuple(dataclasses.replace(p, static_uplift=setting) for p in preset.train.trailing)
                changed = dataclasses.replace(changed, train=dataclasses.replace(changed.train, trailing=trailing))
            return changed
        tables = list(preset.train.trailing)
        tables[index - 2] = dataclasses.replace(tables[index - 2], static_uplift=setting)
        return dataclasses.replace(preset, train=dataclasses.replace(preset.train, trailing=tuple(tables)))
    except ParameterError as err:
        raise ParameterError(f"{v.name} (static_uplift)", err.value, err.reason) from None


def preset_static_heads(preset: Preset, speed_kmh: float | None = None) -> list[StaticHead]:
    """Each pantograph's head of ``preset`` at ``speed_kmh`` (None: the preset's speed) and its roof
    position at time 0, as the catenary's static start needs it (leading first)."""
    vehicle = Vehicle.of(preset)
    speed = preset.simulation.speed_kmh if speed_kmh is None else speed_kmh
    return [PantographStatics.of(PantographModel(p), speed, *vehicle.base(0.0, i)).head
            for i, p in enumerate(preset.pantographs)]
