"""SSP 1.0 export: the catenary, pantograph and vehicle FMUs with their connections and parameter
bindings, for FMI importers that run SSP files (libcosim, ecos, ...).

One pantograph instance per pantograph of the train (``pantograph``, ``pantograph_2``, ...), each
wired to its own contact port of the catenary; the pantographs' positions and the car-roof motion
under them come from the vehicle FMU (a recorded roof motion travels inside the SSP as the CSV
text); the catenary's and the pantographs' speed inputs are bound to the run's constant speed.
Start values of the inputs that initialization reads (the catenary's position and speed, the
pantograph's wire height) are bound too (the catenary's position, speed and contact force, the
pantograph's wire inputs), from the static equilibrium computed here, so that an importer that does
not propagate connections during initialization still starts consistently."""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from master.cosim import Vehicle, fmu_parameters, preset_static_heads
from master.files import OutputError, check_writable_parent
from master.fmu import DEFAULT_BUILD_DIR, build_fmus
from models import interface
from models.catenary.irregularity import profile_text
from models.coupling.slaves import CatenarySlave
from models.interface import instance_name, port_name
from models.presets import Preset
from models.train import roof_motion_text

UNITS = {unit.name: unit for unit in interface.UNITS}
SOURCES = {name: unit.model_identifier for name, unit in UNITS.items()}
#: the name of every component's parameter set: importers that apply one named set to the whole
#: system (ecos: ``init(parameter_set="case")``) get every component's parameters from it
PARAMETER_SET = "case"


def connectors(unit: interface.Unit) -> list[tuple[str, str]]:
    """(name, kind) of the Real inputs and outputs of ``unit``: its SSP connectors."""
    return [(v.name, v.causality) for v in unit.variables if v.causality in ("input", "output") and v.type == "Real"]


def _value(v: bool | int | float | str) -> str:
    if isinstance(v, bool):
        return f"<ssv:Boolean value={quoteattr(str(v).lower())}/>"
    if isinstance(v, int):
        return f"<ssv:Integer value={quoteattr(str(v))}/>"
    if isinstance(v, float):
        return f"<ssv:Real value={quoteattr(repr(v))}/>"
    return f"<ssv:String value={quoteattr(str(v))}/>"


def system_structure(preset_ref: str, preset: Preset, *, overrides: str = "") -> str:
    """The SystemStructure.ssd text for ``preset`` (referred to by name or path ``preset_ref``,
    changed by the FMUs' ``overrides``): one pantograph instance per pantograph of its train."""
    sim, train = preset.simulation, preset.train
    count = train.pantographs
    cat = CatenarySlave(preset)
    forces = cat.initialize(positions=preset.start_positions(), speed=sim.speed, heads=preset_static_heads(preset))
    wires = cat.outputs()
    cat_par, pan_pars = fmu_parameters(preset, preset_ref, overrides=overrides)
    vehicle: dict[str, bool | int | float | str] = {"start_position": float(sim.start_position),
                                                    "speed": float(sim.speed)}
    if count > 1:
        vehicle["pantographs"] = count
        vehicle.update({f"offset_{k + 1}": float(d) for k, d in enumerate(preset.offsets) if k})
    if train.roof_motion is not None:
        vehicle["roof_motion"] = roof_motion_text(train.roof_motion)     # carried inside the SSP
    catenary = {**cat_par, "speed": float(sim.speed)}
    for k, (x0, force) in enumerate(zip(preset.start_positions(), forces, strict=True)):
        catenary[port_name("position", k)] = float(x0)
        catenary[port_name("contact_force", k)] = float(force)
    params: dict[str, dict[str, bool | int | float | str]] = {"vehicle": vehicle, "catenary": catenary}
    base0 = Vehicle.of(preset)
    for k, (par, wire) in enumerate(zip(pan_pars, wires, strict=True)):
        base = base0.base(0.0, k)
        params[instance_name("pantograph", k)] = {
            **par, "speed": float(sim.speed), "use_start_wire_height": True,
            "start_wire_height": wire.wire_height, "wire_height": wire.wire_height, "wire_velocity": 0.0,
            "predicted_height": wire.predicted_height, "wire_compliance": wire.wire_compliance,
            "base_displacement": base.base_displacement, "base_velocity": base.base_velocity}
    components = {"catenary": "catenary", "vehicle": "vehicle"} | {
        instance_name("pantograph", k): "pantograph" for k in range(count)}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
             'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
             'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
             'version="1.0" name="pantocat">',
             '  <ssd:System name="pantocat">', '    <ssd:Elements>']
    for comp, unit in components.items():
        fmu = SOURCES[unit]
        lines.append(f'      <ssd:Component name="{comp}" source="resources/{fmu}.fmu" '
                     'type="application/x-fmu-sharedlibrary">')
        lines.append("        <ssd:Connectors>")
        for name, kind in connectors(UNITS[unit]):
            lines.append(f'          <ssd:Connector name="{name}" kind="{kind}"><ssc:Real/></ssd:Connector>')
        lines.append("        </ssd:Connectors>")
        lines.append("        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>")
        lines.append(f'          <ssv:ParameterSet version="1.0" name="{PARAMETER_SET}"><ssv:Parameters>')
        for name, value in params[comp].items():
            lines.append(f'            <ssv:Parameter name="{name}">{_value(value)}</ssv:Parameter>')
        lines.append("          </ssv:Parameters></ssv:ParameterSet>")
        lines.append("        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>")
        lines.append("      </ssd:Component>")
    lines.append("    </ssd:Elements>")
    lines.append("    <ssd:Connections>")
    for a, av, b, bv in interface.connections(count):
        lines.append(f'      <ssd:Connection startElement="{a}" startConnector="{av}" '
                     f'endElement="{b}" endConnector="{bv}"/>')
    lines.append("    </ssd:Connections>")
    lines.append("  </ssd:System>")
    lines.append(f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{preset.duration!r}"/>')
    lines.append("</ssd:SystemStructureDescription>")
    return "\n".join(lines) + "\n"


def export_ssp(preset_ref: str, preset: Preset, out: Path, build_dir: Path = DEFAULT_BUILD_DIR, *,
               overrides: str = "") -> Path:
    """Write ``out`` (.ssp): SystemStructure.ssd plus resources/*.fmu."""
    out = Path(out)
    check_ssp_out(out)
    fmus = build_fmus(build_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", system_structure(preset_ref, preset, overrides=overrides))
            for fmu in SOURCES.values():
                z.write(fmus[fmu], f"resources/{fmu}.fmu")
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def check_ssp_out(out: Path) -> None:
    """Raise OutputError unless ``out`` is a new file or an SSP file (which is replaced)."""
    out = Path(out)
    if out.is_dir():
        raise OutputError("--out", out, "is a folder; give the path of the .ssp file to write")
    if out.exists():
        try:
            with zipfile.ZipFile(out) as z:
                ours = "SystemStructure.ssd" in z.namelist()
        except (zipfile.BadZipFile, OSError):
            ours = False
        if not ours:
            raise OutputError("--out", out, "exists and is not an SSP file; choose another path")
    check_writable_parent("--out", out)


def export_case(preset: Preset, preset_arg: str, out: Path, build_dir: Path = DEFAULT_BUILD_DIR) -> tuple[Path, str]:
    """Export ``preset`` (given on the command line as ``preset_arg``, then changed) to ``out``. The
    SSP carries the preset itself, so that it can be moved: a shipped preset's name and the FMUs'
    ``overrides`` that turn it into ``preset``, or, for a preset that no overrides can express (a
    value unset that the shipped one sets), the preset's whole TOML text as the FMUs' ``preset``
    parameter; a measured irregularity profile and a roof motion travel as their CSV text. Returns
    the SSP path and how the preset is carried."""
    from models.presets import available_presets, load_preset
    check_ssp_out(Path(out))
    profile = preset.catenary.line.irregularity.profile
    if profile is not None and "\n" not in profile:          # a measured profile travels as its CSV text
        preset = preset.replace(**{"catenary.line.irregularity.profile": profile_text(profile)})
    base_name = preset_arg if preset_arg in available_presets() else "seed-350"
    overrides = preset.overrides_from(load_preset(base_name))
    if overrides is not None and load_preset(base_name).with_overrides(overrides) == preset:
        return export_ssp(base_name, preset, out, build_dir, overrides=overrides), base_name
    return export_ssp(preset.to_toml(), preset, out, build_dir), "as TOML text"
