"""The one declaration of the co-simulation interface: the exchange records, the FMU variable tables
and the connections agree with each other and with the README."""
import pytest

from models.interface import (
    CATENARY,
    CONTACT_PORTS,
    PANTOGRAPH,
    PORT_INPUTS,
    UNITS,
    VEHICLE,
    CatenaryInputs,
    HeadSignals,
    PantographInputs,
    WireSignals,
    connections,
    instance_name,
    markdown_table,
    port_name,
    record_names,
    signals,
)
from tests.helpers import ROOT


def test_readme_variable_tables_are_the_declaration():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for unit in UNITS:
        assert f"**{unit.model_identifier}**\n\n{markdown_table(unit)}\n" in readme, unit.name


def test_exchange_records_are_the_units_inputs_and_outputs():
    assert [n for n in record_names(CatenaryInputs) if n in PORT_INPUTS] == CATENARY.names("input")[:2]
    assert "speed" in CATENARY.names("input")
    assert record_names(WireSignals) == CATENARY.names("output")[:4]
    for port in range(1, CONTACT_PORTS):               # every further contact port: the same, suffixed
        assert [port_name(n, port) for n in record_names(WireSignals)] == \
            CATENARY.names("output")[4 * port:4 * port + 4]
        assert all(port_name(n, port) in CATENARY.names("input") for n in PORT_INPUTS)
    assert record_names(PantographInputs) == PANTOGRAPH.names("input")
    assert record_names(HeadSignals) == PANTOGRAPH.names("output")
    for record in (CatenaryInputs, WireSignals, PantographInputs, HeadSignals):
        assert all(sig.unit and sig.description for sig in signals(record).values())


@pytest.mark.parametrize("count", [1, 2, 4])
def test_every_input_but_the_speeds_is_connected_once(count):
    links = connections(count)
    inputs = [(dst, name) for _, _, dst, name in links]
    assert len(inputs) == len(set(inputs))
    pans = [instance_name("pantograph", k) for k in range(count)]
    every = ({("catenary", n) for n in CATENARY.names("input")}
             | {(p, n) for p in pans for n in PANTOGRAPH.names("input")})
    unused = {("catenary", port_name(n, k)) for k in range(count, CONTACT_PORTS) for n in PORT_INPUTS}
    assert every - set(inputs) - unused == {("catenary", "speed")} | {(p, "speed") for p in pans}   # constants
    assert not set(inputs) & unused
    for k, pan in enumerate(pans):                     # pantograph k on port k, and on the vehicle's k-th outputs
        assert (pan, "contact_force", "catenary", port_name("contact_force", k)) in links
        assert ("vehicle", port_name("position", k), "catenary", port_name("position", k)) in links
        assert ("catenary", port_name("wire_height", k), pan, "wire_height") in links
        assert ("vehicle", port_name("base_displacement", k), pan, "base_displacement") in links
        assert {name for src, name, dst, _ in links if src == "catenary" and dst == pan} == \
            {port_name(n, k) for n in record_names(WireSignals)}
    assert VEHICLE.names("input") == []
