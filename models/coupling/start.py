"""The coupled static start: the catenary at rest, pressed by the pantograph at its start position.

The pantograph enters the catenary's static problem only through its head, as a linear spring:
:class:`StaticHead` (the head height with no contact force, its static drop per newton and the
penalty stiffness). The monolithic solver takes it from its pantograph model; the catenary
co-simulation unit is given it (FMU parameters the master and the SSP export set from the
pantograph's preset), so that both units start from one equilibrium. The pantograph then starts
in static equilibrium against the wire height the catenary settled at, which gives the same force.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from models.catenary.model import CatenaryModel
from models.catenary.reference import newton_piecewise
from models.contact import implicit_contact_force, penalty_law
from models.pantograph.model import PantographModel, PantographStepper
from models.params import ParameterError, check_finite, check_non_negative, check_positive


@dataclass(frozen=True)
class StaticHead:
    """The pantograph head as the catenary's static start sees it.

    free_height: static head height with no contact force, m above the contact wire's support
    height; compliance: its static drop per newton of contact force, m/N; contact_stiffness: the
    penalty stiffness k_n, N/m."""

    free_height: float
    compliance: float
    contact_stiffness: float

    def __post_init__(self) -> None:
        check_finite("head_free_height", self.free_height)
        check_non_negative("head_compliance", self.compliance)
        check_positive("contact_stiffness", self.contact_stiffness)

    def force(self, wire_height: float) -> float:
        """Static contact force against a wire held at ``wire_height`` (m), N."""
        return implicit_contact_force(self.free_height, wire_height, self.compliance, 0.0, self.contact_stiffness)


@dataclass(frozen=True)
class PantographStatics:
    """The pantograph's static response to its load: no-contact displacements ``q_free`` (m), their
    drop per newton of contact force ``dq_df`` (m/N) and the load itself (N)."""

    load: np.ndarray
    q_free: np.ndarray
    dq_df: np.ndarray
    contact_stiffness: float

    @classmethod
    def of(cls, model: PantographModel, speed_kmh: float, base_displacement: float = 0.0,
           base_velocity: float = 0.0) -> PantographStatics:
        load = model.load(model.uplift(speed_kmh), base_displacement, base_velocity)
        q_free, dq_df = model.static_response(load)
        return cls(load, q_free, dq_df, model.params.contact_stiffness)

    @property
    def head(self) -> StaticHead:
        return StaticHead(float(self.q_free[0]), float(-self.dq_df[0]), self.contact_stiffness)

    def start(self, stepper: PantographStepper, force: float) -> None:
        """Put ``stepper`` at rest in static equilibrium under the contact force ``force`` (N)."""
        stepper.set_state(self.q_free + self.dq_df * force, np.zeros(self.q_free.size), self.load, force)


def static_head(model: PantographModel, speed_kmh: float) -> StaticHead:
    """The head of ``model`` under its static plus aerodynamic uplift at ``speed_kmh``."""
    return PantographStatics.of(model, speed_kmh).head


def static_equilibrium(model: CatenaryModel, positions: Sequence[float], heads: Sequence[StaticHead | None]
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static equilibrium of the catenary pressed by ``heads`` at ``positions`` (m; one head per
    pantograph, leading first; None: that pantograph does not press). A position off the line (a
    trailing pantograph not yet on it) meets the rigid wire of the line's end and loads nothing.

    Returns (x, λ, forces): displacements from the unloaded static shape, element corrections,
    contact forces."""
    if len(positions) != len(heads):
        raise ValueError(f"{len(positions)} positions for {len(heads)} heads")
    for position in positions[:1]:
        if not 0.0 <= position <= model.length:
            raise ParameterError("start position", position, f"outside the line [0, {model.length}] m")
    if all(head is None for head in heads):
        return np.zeros(model.n_dof), np.zeros(model.bilinear.n), np.zeros(len(heads))
    bl = model.bilinear
    laws = [penalty_law(h.free_height, h.compliance, h.contact_stiffness) if h is not None else _no_contact
            for h in heads]
    return newton_piecewise(model, model.K, np.zeros(model.n_dof), bl.stiffness, bl.static_force.copy(),
                            1.0, list(zip(positions, laws, strict=True)))


def _no_contact(z_wire: float) -> tuple[float, float]:
    return 0.0, 0.0
