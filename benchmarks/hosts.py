"""Every FMI host of the README's host table on one case, against the master's run with the same
ordering: prints, per host, what it ran, its ordering and the largest contact-force difference.

    python -m benchmarks.hosts [--preset en50318-2002] [--speed 300] [--duration 1]

The case FMUs, the SSP and the container FMUs (sequential and parallel) of the case are written to
a temporary folder; each host runs them with no parameter set. fmusim and OMSimulator come from
``tests/hosts.py`` (built or unpacked from ``../shared/vendor``).
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from benchmarks.common import case_parser

Run = Callable[[], np.ndarray]


def _master(preset, **options) -> np.ndarray:
    from master.cosim import CouplingOptions, Vehicle, cosimulate, direct_ports
    cat, pans = direct_ports(preset)
    opts = CouplingOptions(**options).for_time_step(preset.simulation.time_step)
    return cosimulate(cat, pans, Vehicle.of(preset), duration=preset.duration, options=opts).contact_force


def _last_of_each_time(table: np.ndarray, h: float) -> np.ndarray:
    """The rows of an accumulated-time host at its communication points (the last of each time)."""
    return np.append(np.diff(table["time"]) > 1e-6 * h, True)


def hosts(preset, work: Path) -> list[tuple[str, str, str, Run]]:
    """(host, what it runs, ordering, run) of every host."""
    from master.case_fmus import build_case_fmus
    from master.container import export_container
    from master.ssp import export_case
    from tests import hosts as tools
    h, stop = preset.simulation.time_step, preset.duration
    fmus = build_case_fmus(preset, preset.name, work / "case")
    ssp, _ = export_case(preset, preset.name, work / "case.ssp")
    seq = export_container(preset, preset.name, work / "sequential.fmu")
    par = export_container(preset, preset.name, work / "parallel.fmu", parallel=True)

    def fmpy_api() -> np.ndarray:
        from master.cosim import CouplingOptions, FmuCatenary, FmuPantograph, Vehicle, cosimulate
        from master.fmu import FmuInstance
        with FmuInstance(fmus["PantocatCatenary"], "c") as c, FmuInstance(fmus["PantocatPantograph"], "p") as p:
            return cosimulate(FmuCatenary(c, {}), [FmuPantograph(p, {})], Vehicle.of(preset), duration=stop,
                              options=CouplingOptions().for_time_step(h)).contact_force

    def fmpy_simulate(fmu: Path) -> Run:
        def run() -> np.ndarray:
            out = fmu.with_suffix(".csv")
            subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(fmu), "--output-interval", repr(h),
                            "--output-file", str(out)], check=True, capture_output=True)
            return np.genfromtxt(out, delimiter=",", names=True)["contact_force"]
        return run

    def oms_ssp() -> np.ndarray:
        t = tools.run_omsimulator_ssp(ssp, stop_time=stop, step=h, out=work / "oms-ssp.csv", apply_strings=False)
        return t["pantocat.pantocat.pantograph.contact_force"][_last_of_each_time(t, h)]

    def oms_container() -> np.ndarray:
        t = tools.run_omsimulator_fmu(seq, stop_time=stop, step=h, out=work / "oms-fmu.csv",
                                      expected_errors={"Solver configure": 1})
        return t["model.root.fmu.contact_force"][_last_of_each_time(t, h)]

    def libcosim() -> np.ndarray:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        log_output_level(CosimLogLevel.ERROR)
        ex = CosimExecution.from_ssp_file(ssp_path=str(ssp))
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        name = lambda s: s.decode() if isinstance(s, bytes) else s  # noqa: E731
        index = {name(s.name): s.index for s in ex.slave_infos()}["pantograph"]
        ref = {name(v.name): v.reference for v in ex.slave_variables(index)}["contact_force"]
        forces = [np.nan]
        for _ in range(int(round(stop / h))):
            ex.step()
            forces.append(obs.last_real_values(index, [ref])[0])
        return np.array(forces)

    def ecos() -> np.ndarray:
        return tools.run_ecos_ssp(ssp, stop_time=stop, step=h)

    def fmusim() -> np.ndarray:
        return tools.run_fmusim(seq, stop_time=stop, output_interval=h, out=work / "fmusim.csv")["contact_force"]

    return [("fmpy (API)", "case FMUs, the master's loop", "gauss-seidel", fmpy_api),
            ("fmpy simulate", "container, sequential", "gauss-seidel", fmpy_simulate(seq)),
            ("fmpy simulate", "container, parallel", "jacobi-held", fmpy_simulate(par)),
            ("OMSimulator 3.0", "SSP as exported (Lua)", "jacobi-held", oms_ssp),
            ("OMSimulator 3.0", "container, sequential", "gauss-seidel", oms_container),
            ("libcosim", "SSP, step from its annotation", "jacobi-held", libcosim),
            ("ecos", "SSP, default init()", "jacobi-held", ecos),
            ("fmusim 0.0.39", "container, sequential", "gauss-seidel", fmusim)]


def main() -> int:
    ap = case_parser(__doc__, preset="en50318-2002")
    ap.add_argument("--speed", type=float, default=300.0, help="km/h")
    ap.add_argument("--duration", type=float, default=1.0, help="s")
    args = ap.parse_args()
    from models.presets import load_preset
    preset = load_preset(args.preset).replace(**{"simulation.dropper_model": args.dropper,
                                                 "simulation.speed_kmh": args.speed,
                                                 "simulation.duration": args.duration})
    master = {"gauss-seidel": _master(preset), "jacobi-held": _master(preset, coupling="jacobi", extrapolate=False)}
    sim = preset.simulation
    print(f"{preset.name}, {sim.dropper_model}, {sim.speed_kmh:g} km/h, {preset.duration:g} s, dt {sim.time_step:g} s")
    for ordering, force in master.items():
        print(f"  master {ordering:13s} max {force.max():8.2f} N")
    print(f"{'host':18s} {'runs':32s} {'ordering':13s} {'max |dF| (N)':>13s} {'max F (N)':>10s}")
    with tempfile.TemporaryDirectory(prefix="pantocat-hosts-") as tmp:
        for host, what, ordering, run in hosts(preset, Path(tmp)):
            try:
                force = run()
            except Exception as err:  # noqa: BLE001 - a host that fails is a row of the table
                print(f"{host:18s} {what:32s} {ordering:13s} failed: {type(err).__name__}: {str(err)[:200]}")
                continue
            ref = master[ordering]
            if len(force) != len(ref):
                print(f"{host:18s} {what:32s} {ordering:13s} {len(force)} points against {len(ref)}")
                continue
            diff = np.nanmax(np.abs(force - ref))
            print(f"{host:18s} {what:32s} {ordering:13s} {diff:13.2e} {np.nanmax(force):10.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
