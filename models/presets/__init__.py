"""Named parameter sets (TOML files beside this module) and the :class:`Preset` record.

A preset file has the tables ``[preset]`` (name, description), ``[catenary.*]``, ``[pantograph]``,
``[simulation]`` and ``[assumed]``: every value that had to be assumed, by dotted name, with its
reason. Unknown keys anywhere are an error.
"""
from models.presets.preset import (
    DROPPER_LOADS,
    Preset,
    PresetInfo,
    SimulationParams,
    available_presets,
    check_parameter_name,
    load_preset,
    parse_overrides,
    preset_from_text,
    preset_text,
)

__all__ = ["DROPPER_LOADS", "Preset", "PresetInfo", "SimulationParams", "available_presets", "check_parameter_name",
           "load_preset",
           "parse_overrides", "preset_from_text", "preset_text"]
