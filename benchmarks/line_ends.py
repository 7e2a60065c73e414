"""How much the line's ends reflect: a pulse test of the pinned and the absorbing end.

    python -m benchmarks.line_ends [--preset en50318-2002] [--json results/line-ends.json]

A force pulse (Gaussian, 100 N, 10 ms wide) pushes the contact wire up 2.5 spans before the line's
last support, and the wire's height is recorded 1.25 spans before it. The same is done on the
same line run on for 20 more spans, whose far end is too far away to answer within the time
window: what the short line records beyond it is the end's reflection. Printed for each end
condition: the first echo (the largest difference within −0.25…+0.75 s of the time a string
wave would take to come back from the end) over the incident pulse (the largest height within
0.5 s of its arrival), and the rms of the difference after that, up to the time the line's
start could answer, over the rms of the response there. README holds this script's output.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from benchmarks.common import command_line, machine_line, module_name, parser, write_json

EXTRA_SPANS = 20
PULSE_N, PULSE_S = 100.0, 0.010


def heights(preset, ends: str, n_spans: int, pulse_x: float, observe_x: float, duration: float) -> np.ndarray:
    """The contact wire's height at ``observe_x`` under the pulse at ``pulse_x``, every step."""
    from models.catenary.model import CatenaryModel
    from models.catenary.stepper import CatenaryStepper
    from models.integrators import GeneralizedAlpha
    case = preset.replace(**{"catenary.line.n_spans": n_spans, "catenary.line.ends": ends})
    sim = case.simulation
    model = CatenaryModel(case.catenary, sim.dropper_model)
    stepper = CatenaryStepper(model, sim.time_step, GeneralizedAlpha.from_rho_inf(sim.rho_inf), contacts=2)
    stepper.set_static_state(np.zeros(model.n_dof), np.zeros(model.bilinear.n), [0.0, 0.0], [pulse_x, observe_x])
    out = []
    for n in range(int(round(duration / sim.time_step))):
        t = (n + 1) * sim.time_step
        force = PULSE_N * math.exp(-0.5 * ((t - 4 * PULSE_S) / PULSE_S) ** 2)
        stepper.solve_force(stepper.predict([pulse_x, observe_x]), [force, 0.0])
        out.append(stepper.wire_heights[1] - model.static_height(observe_x)[0])
    return np.array(out)


def measure(preset_name: str) -> dict[str, Any]:
    from models.presets import load_preset
    preset = load_preset(preset_name)
    line = preset.catenary.line
    n, span = line.n_spans, line.span_length
    pulse_x, observe_x = (n - 2.5) * span, (n - 1.25) * span
    wire = preset.catenary.contact_wire
    c = math.sqrt(wire.tension / wire.mass_per_length)
    duration = 1.8 * pulse_x / c                        # before the line's start could answer
    dt = preset.simulation.time_step
    t = dt * np.arange(1, int(round(duration / dt)) + 1)
    arrive = 4 * PULSE_S + (observe_x - pulse_x) / c    # the pulse at the observation point
    echo = arrive + 2 * (line.length - observe_x) / c   # the end's first echo there (string waves)
    far = heights(preset, "pinned", n + EXTRA_SPANS, pulse_x, observe_x, duration)
    incident = float(np.abs(far[(t > arrive - 0.1) & (t < arrive + 0.5)]).max())
    first, later = (t > echo - 0.25) & (t < echo + 0.75), t >= echo + 0.75
    rows = []
    for ends in ("pinned", "absorbing"):
        diff = heights(preset, ends, n, pulse_x, observe_x, duration) - far
        rows.append({"ends": ends, "first_echo": float(np.abs(diff[first]).max() / incident),
                     "later_rms": float(np.sqrt(np.mean(diff[later] ** 2) / np.mean(far[later] ** 2)))})
    return {"preset": preset_name, "wave_speed_m_s": c, "pulse_m": pulse_x, "observe_m": observe_x,
            "window_s": duration, "incident_m": incident, "arrive_s": arrive, "echo_s": echo, "rows": rows}


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--preset", nargs="+", default=["en50318-2002", "seed-350"], help="shipped presets")
    args = ap.parse_args()
    results = [measure(p) for p in args.preset]
    print(f"`{command_line(module_name(__file__))}`\n\n{machine_line()}\n")
    print("| line | wave speed √(T/ρ) (m/s) | end | first echo / incident (peak) | later: difference / response "
          "(rms) |")
    print("|---|---|---|---|---|")
    for r in results:
        for row in r["rows"]:
            print(f"| {r['preset']} | {r['wave_speed_m_s']:.0f} | {row['ends']} | {row['first_echo']:.2f} | "
                  f"{row['later_rms']:.2f} |")
    write_json(args.json, module_name(__file__), {"results": results})


if __name__ == "__main__":
    main()
