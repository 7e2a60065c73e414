"""Parameter records and presets: validation, unknown keys, round trips."""
import tomllib

import pytest

from models.params import ParameterError
from models.presets import available_presets, load_preset


def test_shipped_presets_load():
    assert {"en50318-2002", "seed-350"} <= set(available_presets())
    for name in available_presets():
        preset = load_preset(name)
        assert preset.name == name
        assert preset.assumed, f"{name} lists no assumed values"


def test_round_trip_through_toml(tmp_path):
    preset = load_preset("seed-350")
    path = tmp_path / "p.toml"
    path.write_text(preset.to_toml())
    assert load_preset(path) == preset


def _write(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def _modified(tmp_path, old, new):
    text = load_preset("en50318-2002").to_toml()
    assert old in text
    return _write(tmp_path, text.replace(old, new))


def test_negative_tension_is_refused(tmp_path):
    path = _modified(tmp_path, "tension = 20000.0", "tension = -20000.0")
    with pytest.raises(ParameterError) as err:
        load_preset(path)
    assert err.value.field == "catenary.contact_wire.tension"
    assert err.value.value == -20000.0
    assert "catenary.contact_wire.tension" in str(err.value) and "-20000" in str(err.value)


def test_dropper_outside_its_span_is_refused(tmp_path):
    path = _modified(tmp_path, "49.5, 55.0]", "49.5, 61.0]")
    with pytest.raises(ParameterError) as err:
        load_preset(path)
    assert err.value.field == "catenary.line.dropper_positions[8]"
    assert "outside its span" in str(err.value)


def test_unknown_key_is_refused(tmp_path):
    path = _modified(tmp_path, "tension = 16000.0", "tension = 16000.0\ntensoin = 1.0")
    with pytest.raises(ParameterError) as err:
        load_preset(path)
    assert err.value.field == "catenary.messenger_wire.tensoin"
    assert "unknown key" in str(err.value)


def test_wrong_type_and_bad_toml(tmp_path):
    with pytest.raises(ParameterError, match="speed_kmh"):
        load_preset(_modified(tmp_path, "speed_kmh = 300.0", 'speed_kmh = "fast"'))
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_preset(_write(tmp_path, "[catenary\n"))
    with pytest.raises(ParameterError, match="unknown preset"):
        load_preset("no-such-preset")


def test_assumed_entries_must_name_parameters(tmp_path):
    path = _modified(tmp_path, "[assumed]\n", '[assumed]\n"catenary.line.nonsense" = "x"\n')
    with pytest.raises(ParameterError, match="assumed.catenary.line.nonsense"):
        load_preset(path)


def test_replace_validates_and_names_the_field():
    preset = load_preset("en50318-2002")
    assert preset.replace(**{"catenary.contact_wire.tension": 25000}).catenary.contact_wire.tension == 25000.0
    with pytest.raises(ParameterError) as err:
        preset.replace(**{"catenary.contact_wire.tension": 0})
    assert err.value.field == "catenary.contact_wire.tension"
    with pytest.raises(ParameterError, match="unknown parameter"):
        preset.replace(**{"catenary.contact_wire.tensoin": 1.0})
    with pytest.raises(ParameterError, match="simulation.dropper_model"):
        preset.replace(**{"simulation.dropper_model": "chain"})


def test_duration_beyond_the_line_is_refused():
    preset = load_preset("seed-350")
    with pytest.raises(ParameterError) as err:
        preset.replace(**{"simulation.duration": 20.0})
    assert err.value.field == "simulation.duration"


def test_pantograph_lists_must_match():
    preset = load_preset("seed-350")
    with pytest.raises(ParameterError, match="pantograph.dampings"):
        preset.replace(**{"pantograph.dampings": [1.0, 2.0]})


def test_written_preset_is_valid_toml():
    data = tomllib.loads(load_preset("seed-350").to_toml())
    assert data["catenary"]["line"]["n_spans"] == 20
