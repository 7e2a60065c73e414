"""Monolithic solver: invariants of whole runs."""
import subprocess
import sys

import numpy as np
import pytest

from models.coupling.monolithic import MonolithicSolver
from models.presets import load_preset
from tests.helpers import ROOT, short_line


@pytest.mark.parametrize("name, changes", [
    ("en50318-2002", {"simulation.speed_kmh": 250.0}),
    ("seed-350", {"simulation.duration": 4.0}),
])
def test_mean_contact_force_equals_static_uplift(name, changes):
    """Momentum balance of the pantograph over the run: the time-average of the contact force is
    the static plus aerodynamic uplift minus the ground spring's mean force k_N·mean(q_N)."""
    preset = load_preset(name).replace(**changes)
    solver = MonolithicSolver(preset)
    lowest: list[float] = []
    result = solver.run(observe=lambda step: lowest.append(float(solver.pan_step.q[-1])))
    assert len(lowest) == result.time.size
    pan = preset.pantograph
    expected = (pan.static_uplift + pan.aerodynamic_force(preset.simulation.speed_kmh)
                - pan.stiffnesses[-1] * np.mean(lowest))
    assert result.contact_force.mean() == pytest.approx(expected, rel=0.01)
    # and the run is not trivial: the force varies and stays in contact
    assert result.contact_force.std() > 0.1 * expected


def test_start_from_static_equilibrium_has_no_transient():
    """At walking pace the pantograph stays in its static equilibrium: no start-up transient."""
    preset = short_line(**{"simulation.speed_kmh": 0.1, "simulation.start_position": 100.0,
                           "simulation.duration": 0.2})
    solver = MonolithicSolver(preset)
    start: list[float] = []
    result = solver.run(observe=lambda step: start.append(float(solver.pan_step.q[-1])) if step == 0 else None)
    f0 = result.contact_force[0]
    assert f0 == pytest.approx(preset.pantograph.static_uplift - preset.pantograph.stiffnesses[-1] * start[0],
                               rel=1e-9)
    assert np.abs(result.contact_force - f0).max() < 1e-3 * f0
    assert np.abs(solver.cat_step.v).max() < 1e-3      # quasi-static: train speed × wire slope


def test_contact_force_of_the_three_dropper_models_agree():
    """The seed paper's finding (contact force within 1.5 % across dropper models), point by point in
    the 0–20 Hz band: the beam model against the rod, and the spring model with a k_id twice the
    rod's stiffness (with the reference's massless droppers the spring of the rod's stiffness is the
    rod itself). Each model must really differ from the rod, else the comparison proves nothing."""
    from master.analysis import lowpass
    preset = short_line(spans=6, **{"simulation.speed_kmh": 300.0, "simulation.start_position": 60.0,
                                    "simulation.duration": 2.5})
    dt = preset.simulation.time_step
    rod = lowpass(MonolithicSolver(preset).run().contact_force, dt)
    k_rod = preset.catenary.droppers.axial_stiffness
    variants = {"beam": preset.with_dropper_model("beam"),
                "spring": preset.with_dropper_model("spring").replace(
                    **{"catenary.droppers.spring_stiffness": 2.0 * k_rod})}
    for name, variant in variants.items():
        f = lowpass(MonolithicSolver(variant).run().contact_force, dt)
        gap = np.abs(f - rod).max() / np.abs(rod).max()
        assert 1e-5 < gap < 0.05, name
        assert f.std() == pytest.approx(rod.std(), rel=0.015), name


def test_physics_core_never_imports_fmi_code():
    code = ("import sys, models, models.coupling.monolithic, models.coupling.slaves, models.interface, "
            "models.catenary.stepper, models.catenary.reference, models.presets; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('fmpy', 'pythonfmu', 'fmus', 'master')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    import re
    pattern = re.compile(r"^\s*(from|import)\s+(fmpy|pythonfmu|fmus|master)\b", re.MULTILINE)
    for path in (ROOT / "models").rglob("*.py"):
        assert not pattern.search(path.read_text()), path
