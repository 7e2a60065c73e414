"""What the FMI calls of one exchange cost, against the physics they wrap.

    python -m benchmarks.fmi_overhead [--duration 2] [--json results/fmi_overhead.json]

Runs the default job through the FMUs (seed-350, rod, 350 km/h, Gauss–Seidel, exchange every
time step) with timers around the master's FMI calls (``fmi2SetReal``, ``fmi2DoStep``,
``fmi2GetReal`` of each FMU) and around the physics inside the FMUs (the slaves' ``do_step``, whose
catenary share includes the next step's prediction and its affine response: the second
complementarity solve). Prints µs per exchange: the FMI calls, the physics, their difference (what
fmpy, ctypes, the FMU's C layer and pythonfmu's Python layer add), and the master's own loop.
"""
from __future__ import annotations

import sys
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from benchmarks.common import command_line, machine_line, module_name, parser, write_json


def _timed(table: dict[str, float], key: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            table[key] += time.perf_counter() - t0
    return wrapper


def measure(duration: float) -> dict[str, Any]:
    from master.fmu import DEFAULT_BUILD_DIR, FmuInstance
    from master.run import run_fmus
    from models.presets import load_preset
    spent: dict[str, float] = defaultdict(float)
    patched: list[Any] = []

    def patch_slaves() -> None:                   # once the FMUs have imported their package
        module = sys.modules.get("pantocat_models.coupling.slaves")
        if module is None or patched:
            return
        for name in ("CatenarySlave", "PantographSlave"):
            cls = getattr(module, name)
            patched.append((cls, cls.do_step))
            cls.do_step = _timed(spent, f"physics {name}", cls.do_step)

    originals = {name: getattr(FmuInstance, name) for name in ("set_reals_by_ref", "get_reals_by_ref", "do_step")}

    def call(name: str) -> Callable[..., Any]:
        def wrapper(self: Any, *args: Any) -> Any:
            if name == "do_step":
                patch_slaves()
            t0 = time.perf_counter()
            try:
                return originals[name](self, *args)
            finally:
                spent[f"fmi {name}"] += time.perf_counter() - t0
        return wrapper

    for name in originals:
        setattr(FmuInstance, name, call(name))
    from master import cosim
    starts = {cls: cls.initialize for cls in (cosim.FmuCatenary, cosim.FmuPantograph)}
    for cls, fn in starts.items():
        cls.initialize = _timed(spent, "start", fn)            # type: ignore[method-assign]
    try:
        preset = load_preset("seed-350").replace(**{"simulation.duration": duration})
        result = run_fmus(preset, build_dir=DEFAULT_BUILD_DIR)
    finally:
        for name, fn in originals.items():
            setattr(FmuInstance, name, fn)
        for cls, fn in starts.items():
            cls.initialize = fn                                 # type: ignore[method-assign]
        for cls, fn in patched:
            cls.do_step = fn
    n = round(duration / preset.simulation.time_step)
    start = spent.pop("start", 0.0)
    per = {key: 1e6 * value / n for key, value in spent.items()}
    fmi = sum(v for k, v in per.items() if k.startswith("fmi "))
    physics = sum(v for k, v in per.items() if k.startswith("physics "))
    loop = 1e6 * (float(result.wall_time) - start) / n
    return {"exchanges": n, "start_s": start, "per_exchange_us": per, "fmi_us": fmi, "physics_us": physics,
            "fmi_layer_us": fmi - physics, "master_us": loop - fmi, "loop_us": loop}


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated time, s")
    args = ap.parse_args()
    r = measure(args.duration)
    print(f"`{command_line(module_name(__file__))}`\n\n{machine_line()}\n")
    print(f"seed-350, rod, {args.duration:g} s through the FMUs, {r['exchanges']} exchanges after a start of "
          f"{r['start_s']:.2f} s; µs per exchange:\n")
    print("| part | µs |\n|---|---|")
    for key, value in sorted(r["per_exchange_us"].items()):
        print(f"| {key} | {value:.0f} |")
    print(f"| all FMI calls | {r['fmi_us']:.0f} |\n| the physics inside them | {r['physics_us']:.0f} |\n"
          f"| the FMI layers (fmpy, C, pythonfmu) | {r['fmi_layer_us']:.0f} |\n"
          f"| the master's own loop | {r['master_us']:.0f} |\n| the exchange | {r['loop_us']:.0f} |")
    write_json(args.json, module_name(__file__), r)


if __name__ == "__main__":
    main()
