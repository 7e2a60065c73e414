"""Penalty contact between the pantograph head and the contact wire (seed eq. 21).

F = k_n · d if d ≥ 0 else 0, with the penetration d = z_head − z_wire (m) and k_n = 50 000 N/m by
default. Within an implicit step both heights are affine in the force at the end of the step,
z_head = h0 − c_head·F and z_wire = w0 + c_wire·F (compliances c in m/N), so the force solves the
complementarity problem F ≥ 0, F/k_n − d(F) ≥ 0, F·(F/k_n − d(F)) = 0, whose solution is
:func:`implicit_contact_force`.
"""
from __future__ import annotations


def penalty_force(penetration: float, stiffness: float) -> float:
    """Contact force of the penalty law, N (zero when the head is below the wire)."""
    return stiffness * penetration if penetration > 0.0 else 0.0


def implicit_contact_force(head_free: float, wire_free: float, head_compliance: float,
                           wire_compliance: float, stiffness: float) -> float:
    """Force at the end of a step for affine head and wire responses (see the module docstring)."""
    gap = head_free - wire_free
    if gap <= 0.0:
        return 0.0
    return gap / (1.0 / stiffness + head_compliance + wire_compliance)
