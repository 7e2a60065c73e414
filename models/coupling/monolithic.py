"""Monolithic solver: the catenary and the pantograph coupled directly in one process.

Both are integrated with the same generalized-α scheme and step; within each step the contact force,
the dropper slackening and the pantograph head are solved together, implicitly (see
:mod:`models.catenary.stepper`). The run starts from the coupled static equilibrium
(:mod:`models.coupling.start`), so there is no start-up transient. This solver is the reference
against which the FMU co-simulation is measured.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from models.catenary.model import CatenaryModel
from models.catenary.reference import ReferenceStepper
from models.catenary.stepper import CatenaryStepper, Stepper
from models.coupling.record import CatenaryProbe, RunInfo, RunResult
from models.coupling.start import PantographStatics, static_equilibrium
from models.integrators import GeneralizedAlpha
from models.pantograph.model import PantographModel, PantographStepper
from models.presets import Preset
from models.timegrid import on_line, step_count, whole_multiple

Progress = Callable[[int, int], None]
"""progress(step, n_steps), called now and then."""


class MonolithicSolver:
    """Couple a :class:`CatenaryModel` and a :class:`PantographModel` for one preset.

    ``reference=True`` uses the refactorizing :class:`ReferenceStepper` instead of the fast scheme;
    ``lumped_mass`` uses the catenary's HRZ-lumped mass (for comparisons with solvers that need it).
    """

    def __init__(self, preset: Preset, *, reference: bool = False, lumped_mass: bool = False):
        self.preset = preset
        sim = preset.simulation
        self.catenary = CatenaryModel(preset.catenary, sim.dropper_model, lumped_mass)
        self.pantograph = PantographModel(preset.pantograph)
        self.scheme = GeneralizedAlpha.from_rho_inf(sim.rho_inf)
        self.dt = sim.time_step
        stepper = ReferenceStepper if reference else CatenaryStepper
        self.cat_step: Stepper[Any] = stepper(self.catenary, self.dt, self.scheme)
        self.pan_step = PantographStepper(self.pantograph, self.dt, self.scheme)
        self.statics = PantographStatics.of(self.pantograph, sim.speed_kmh)
        self.n_steps = step_count(preset.duration, self.dt)
        out = sim.output_step
        self.output_every = 1 if out is None else whole_multiple("simulation.output_step", out, self.dt)

    def start(self) -> None:
        """Put both models in their coupled static equilibrium at the start position."""
        x0 = self.preset.simulation.start_position
        x, lam, force = static_equilibrium(self.catenary, x0, self.statics.head)
        self.cat_step.set_static_state(x, lam, force, x0)
        self.statics.start(self.pan_step, force)

    def run(self, *, progress: Progress | None = None, observe: Callable[[int], None] | None = None) -> RunResult:
        """Run the whole simulation; ``progress(step, n_steps)`` is called now and then,
        ``observe(step)`` after the start (step 0) and at every recorded step (to read the
        steppers' state, e.g. the pantograph's mass displacements ``pan_step.q``)."""
        sim = self.preset.simulation
        cs, ps = self.cat_step, self.pan_step
        k_n = self.preset.pantograph.contact_stiffness
        n_out = self.n_steps // self.output_every + 1
        probe = CatenaryProbe(self.catenary, capacity=n_out, head_height=True)

        wall0 = time.perf_counter()
        self.start()
        x0, v = sim.start_position, sim.speed
        length = self.catenary.length
        probe.record(cs, 0.0, x0, ps.q[0])
        if observe:
            observe(0)
        load = self.statics.load                      # constant speed, no roof motion
        report_every = max(1, self.n_steps // 100)
        for n in range(self.n_steps):
            t1 = (n + 1) * self.dt
            xp = on_line(x0 + v * t1, length)
            head_free = ps.predict(load)
            force = cs.solve_penalty(cs.predict(xp), head_free, ps.compliance, k_n)
            ps.finish(force)
            if (n + 1) % self.output_every == 0:
                probe.record(cs, t1, xp, ps.q[0])
            if observe:
                observe(n + 1)
            if progress and (n + 1) % report_every == 0:
                progress(n + 1, self.n_steps)
        wall = time.perf_counter() - wall0
        rows = probe.recorder.rows
        return RunResult.assemble(self.preset, head_height=rows["head_height"], catenary_rows=rows,
                                  layout=probe.layout, wall_time=wall,
                                  info=RunInfo("monolithic", self.dt, self.n_steps))
