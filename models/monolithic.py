"""Monolithic solver: the catenary and the pantograph coupled directly in one process.

Both are integrated with the same generalized-α scheme and step; within each step the contact force,
the dropper slackening and the pantograph head are solved together, implicitly (see
:mod:`models.catenary.dynamics`). The run starts from the static equilibrium of the catenary with
the pantograph pressed against it at its start position, so there is no start-up transient. This
solver is the reference against which the FMU co-simulation is measured.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from models.catenary.dynamics import CatenaryStepper, ReferenceStepper, static_equilibrium
from models.catenary.model import DROPPER, SUPPORT, CatenaryModel
from models.integrators import GeneralizedAlpha
from models.pantograph.model import PantographModel, PantographStepper
from models.presets import Preset

RoofMotion = Callable[[float], tuple[float, float]]
"""Car-roof motion: time (s) -> (vertical displacement m, velocity m/s)."""


@dataclass
class RunResult:
    """Time series of one run, sampled at ``time`` (s), and what describes them.

    position: pantograph position (m); contact_force (N); head_height and wire_height: pantograph head
    and contact wire at the contact point, m above the contact wire's support height;
    dropper_force: (nt, nd) tension of every dropper, N; support_uplift: (nt, ns) contact wire rise at
    every interior registration point from its static position, m; support_force: (nt, ns) messenger
    support loads, N; slack_droppers: number of slack droppers; pantograph: (nt, N) mass displacements.
    """

    preset: Preset
    dropper_model: str
    time: np.ndarray
    position: np.ndarray
    contact_force: np.ndarray
    head_height: np.ndarray
    wire_height: np.ndarray
    dropper_force: np.ndarray
    support_uplift: np.ndarray
    support_force: np.ndarray
    slack_droppers: np.ndarray
    pantograph: np.ndarray
    dropper_x: np.ndarray
    dropper_span: np.ndarray
    dropper_index: np.ndarray
    dropper_static_force: np.ndarray
    support_x: np.ndarray
    wall_time: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def simulated_time(self) -> float:
        return float(self.time[-1] - self.time[0])


class MonolithicSolver:
    """Couple a :class:`CatenaryModel` and a :class:`PantographModel` for one preset.

    ``reference=True`` uses the refactorizing :class:`ReferenceStepper` instead of the fast scheme.
    ``roof_motion`` prescribes the car-roof motion (default: none); ``lumped_mass`` uses the
    catenary's HRZ-lumped mass (for comparisons with solvers that need it).
    """

    def __init__(self, preset: Preset, dropper_model: str | None = None, reference: bool = False,
                 roof_motion: RoofMotion | None = None, lumped_mass: bool = False):
        self.preset = preset
        self.dropper_model = dropper_model or preset.simulation.dropper_model
        sim = preset.simulation
        self.catenary = CatenaryModel(preset.catenary, self.dropper_model, lumped_mass)
        self.pantograph = PantographModel(preset.pantograph)
        self.scheme = GeneralizedAlpha.from_rho_inf(sim.rho_inf)
        self.dt = sim.time_step
        stepper = ReferenceStepper if reference else CatenaryStepper
        self.cat_step = stepper(self.catenary, self.dt, self.scheme)
        self.pan_step = PantographStepper(self.pantograph, self.dt, self.scheme)
        self.roof_motion = roof_motion
        self._steady_load: np.ndarray | None = None
        self.n_steps = int(round(preset.duration / self.dt))
        out = sim.output_step
        self.output_every = 1 if out is None else int(round(out / self.dt))

    def _pantograph_load(self, t: float) -> np.ndarray:
        if self.roof_motion is None:
            if self._steady_load is None:
                self._steady_load = self.pantograph.load(self.pantograph.uplift(self.preset.simulation.speed_kmh))
            return self._steady_load
        zb, vb = self.roof_motion(t)
        return self.pantograph.load(self.pantograph.uplift(self.preset.simulation.speed_kmh), zb, vb)

    def start(self) -> None:
        """Put both models in their coupled static equilibrium at the start position."""
        sim, pan = self.preset.simulation, self.pantograph
        load = self._pantograph_load(0.0)
        q_free, dq_df = pan.static_response(load)
        x0 = sim.start_position
        x, lam, force = static_equilibrium(self.catenary, x0, q_free[0], -dq_df[0],
                                           self.preset.pantograph.contact_stiffness)
        self.cat_step.set_static_state(x, lam, force, x0)
        self.pan_step.set_state(q_free + dq_df * force, np.zeros(pan.n), load, force)

    def run(self, progress: Callable[[int, int], None] | None = None) -> RunResult:
        """Run the whole simulation; ``progress(step, n_steps)`` is called now and then."""
        sim = self.preset.simulation
        cat, cs, ps = self.catenary, self.cat_step, self.pan_step
        k_n = self.preset.pantograph.contact_stiffness
        bl = cat.bilinear
        drop = np.flatnonzero(bl.kind == DROPPER)
        sup = np.flatnonzero(bl.kind == SUPPORT)
        reg = cat.registration_dofs()
        n_out = self.n_steps // self.output_every + 1
        nd, ns = drop.size, sup.size
        rec = {k: np.zeros(n_out) for k in ("time", "position", "contact_force", "head", "wire")}
        rec_drop = np.zeros((n_out, nd))
        rec_up = np.zeros((n_out, ns))
        rec_sup = np.zeros((n_out, ns))
        rec_slack = np.zeros(n_out, dtype=np.int32)
        rec_pan = np.zeros((n_out, self.pantograph.n))

        wall0 = time.perf_counter()
        self.start()

        def record(i: int, t: float, xp: float) -> None:
            forces = cs.element_forces()
            rec["time"][i], rec["position"][i] = t, xp
            rec["contact_force"][i] = cs.contact_force
            rec["head"][i] = ps.q[0]
            rec["wire"][i] = cs.contact_wire_height
            rec_drop[i] = forces[drop]
            rec_sup[i] = forces[sup]
            rec_up[i] = cs.x[reg]
            rec_slack[i] = int(np.count_nonzero(cs.lam[drop] > 0))
            rec_pan[i] = ps.q

        x0, v = sim.start_position, sim.speed
        record(0, 0.0, x0)
        report_every = max(1, self.n_steps // 100)
        for n in range(self.n_steps):
            t1 = (n + 1) * self.dt
            xp = x0 + v * t1
            head_free = ps.predict(self._pantograph_load(t1))
            cs.predict(xp)
            force = cs.solve_penalty(head_free, ps.compliance, k_n)
            ps.finish(force)
            if (n + 1) % self.output_every == 0:
                record((n + 1) // self.output_every, t1, xp)
            if progress and (n + 1) % report_every == 0:
                progress(n + 1, self.n_steps)
        wall = time.perf_counter() - wall0
        st = cat.stations
        return RunResult(
            preset=self.preset, dropper_model=self.dropper_model,
            time=rec["time"], position=rec["position"], contact_force=rec["contact_force"],
            head_height=rec["head"], wire_height=rec["wire"], dropper_force=rec_drop,
            support_uplift=rec_up, support_force=rec_sup, slack_droppers=rec_slack, pantograph=rec_pan,
            dropper_x=st.x[st.dropper], dropper_span=st.dropper_span, dropper_index=st.dropper_index,
            dropper_static_force=cat.shape.dropper_force.copy(), support_x=st.x[st.support[1:-1]],
            wall_time=wall, info={"n_dof": cat.n_dof, "n_steps": self.n_steps, "time_step": self.dt})


def run_monolithic(preset: Preset, dropper_model: str | None = None, **kwargs) -> RunResult:
    """Build and run a :class:`MonolithicSolver`."""
    return MonolithicSolver(preset, dropper_model, **kwargs).run()
