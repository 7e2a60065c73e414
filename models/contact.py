"""Penalty contact between the pantograph head and the contact wire (seed eq. 21), in every form
the solvers use; the only place the law is written.

F = k_n · d if d ≥ 0 else 0, with the penetration d = z_head − z_wire (m) and k_n = 50 000 N/m by
default. Within an implicit step both heights are affine in the force at the end of the step,
z_head = h0 − c_head·F and z_wire = w0 + c_wire·F (compliances c in m/N), so the force solves the
complementarity problem F ≥ 0, F/k_n − d(F) ≥ 0, F·(F/k_n − d(F)) = 0, whose solution is
:func:`implicit_contact_force`. :func:`penalty_law` is the same law as a function of the wire
height alone, with its derivative (for Newton iterations: the static start and the reference
stepper). The fast catenary stepper solves it as the bordered row of its complementarity problem
(:meth:`models.catenary.stepper.CatenaryStepper.solve_penalty`), with the matrix entry
``(1/k_n + c_head)/w`` that :func:`contact_flexibility` gives.
"""
from __future__ import annotations

from collections.abc import Callable

ContactLaw = Callable[[float], tuple[float, float]]
"""Wire height z (m) -> (contact force F in N, dF/dz in N/m)."""


def contact_flexibility(head_compliance: float, stiffness: float) -> float:
    """1/k_n + c_head: the force's flexibility from the penalty spring and the head, m/N."""
    return 1.0 / stiffness + head_compliance


def implicit_contact_force(head_free: float, wire_free: float, head_compliance: float,
                           wire_compliance: float, stiffness: float) -> float:
    """Force at the end of a step for affine head and wire responses (see the module docstring)."""
    gap = head_free - wire_free
    if gap <= 0.0:
        return 0.0
    return gap / (contact_flexibility(head_compliance, stiffness) + wire_compliance)


def penalty_law(head_free: float, head_compliance: float, stiffness: float) -> ContactLaw:
    """The penalty contact against a head that rests at ``head_free`` without contact and drops by
    ``head_compliance`` per newton, as a function of the wire height: z_wire -> (F, dF/dz_wire)."""
    k_eq = stiffness / (1.0 + stiffness * head_compliance)      # = 1 / contact_flexibility(...)

    def law(z_wire: float) -> tuple[float, float]:
        gap = head_free - z_wire
        return (k_eq * gap, -k_eq) if gap > 0 else (0.0, 0.0)
    return law
