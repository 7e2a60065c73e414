"""Small models shared by the tests."""
from __future__ import annotations

from models.presets import Preset, load_preset


def short_line(spans: int = 4, element_length: float = 1.0, **changes) -> Preset:
    """The EN 50318 reference catenary cut to a few spans, with a coarse mesh: fast to build."""
    preset = load_preset("en50318-2002").replace(**{
        "catenary.line.n_spans": spans,
        "catenary.line.element_length": element_length,
    })
    return preset.replace(**changes) if changes else preset
