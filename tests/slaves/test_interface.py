"""The one declaration of the co-simulation interface: the exchange records, the FMU variable tables
and the connections agree with each other and with the README."""
from models.interface import (
    CATENARY,
    PANTOGRAPH,
    UNITS,
    VEHICLE,
    CatenaryInputs,
    HeadSignals,
    PantographInputs,
    WireSignals,
    connections,
    markdown_table,
    record_names,
    signals,
)
from tests.helpers import ROOT


def test_readme_variable_tables_are_the_declaration():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for unit in UNITS:
        assert f"**{unit.model_identifier}**\n\n{markdown_table(unit)}\n" in readme, unit.name


def test_exchange_records_are_the_units_inputs_and_outputs():
    assert record_names(CatenaryInputs) == CATENARY.names("input")
    assert record_names(WireSignals) == CATENARY.names("output")[:4]
    assert record_names(PantographInputs) == PANTOGRAPH.names("input")
    assert record_names(HeadSignals) == PANTOGRAPH.names("output")
    for record in (CatenaryInputs, WireSignals, PantographInputs, HeadSignals):
        assert all(sig.unit and sig.description for sig in signals(record).values())


def test_every_input_but_the_speeds_is_connected_once():
    links = connections()
    inputs = [(dst, name) for _, _, dst, name in links]
    assert len(inputs) == len(set(inputs))
    unconnected = {(u.name, n) for u in UNITS for n in u.names("input")} - set(inputs)
    assert unconnected == {("catenary", "speed"), ("pantograph", "speed")}    # bound as constants
    assert ("pantograph", "contact_force", "catenary", "contact_force") in links
    assert ("vehicle", "position", "catenary", "position") in links
    assert {name for src, name, _, _ in links if src == "catenary"} == set(record_names(WireSignals))
    assert VEHICLE.names("input") == []
