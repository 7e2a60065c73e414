"""Pantograph parameters: a chain of lumped masses (SI units)."""
from __future__ import annotations

from dataclasses import dataclass

from models.params import ParameterError, check_non_negative, check_plausible, check_positive


@dataclass(frozen=True)
class PantographParams:
    """An N-mass pantograph chain, mass 1 (the head, in contact) on top.

    masses: kg, head first; stiffnesses and dampings: N/m and N·s/m of the link below each mass
    (mass i to mass i+1, the last one to the car roof); static_uplift: net upward force on the
    lowest mass, N (the masses' weight is taken as balanced by it); aero_coefficients (a, b, c):
    aerodynamic uplift a·v² + b·v + c with v in km/h, N, added to the static uplift;
    contact_stiffness: penalty stiffness k_n of the contact, N/m.
    """

    masses: tuple[float, ...]
    stiffnesses: tuple[float, ...]
    dampings: tuple[float, ...]
    static_uplift: float = 120.0
    aero_coefficients: tuple[float, ...] = (0.0, 0.0, 0.0)
    contact_stiffness: float = 5.0e4

    def __post_init__(self) -> None:
        n = len(self.masses)
        if n < 1:
            raise ParameterError("masses", self.masses, "needs at least one mass")
        for name in ("stiffnesses", "dampings"):
            if len(getattr(self, name)) != n:
                raise ParameterError(name, getattr(self, name), f"needs {n} values, one per mass")
        for i, m in enumerate(self.masses):
            check_positive(f"masses[{i}]", m)
            check_plausible(f"masses[{i}]", m, 0.1, 1000.0, "kg")
        for i, k in enumerate(self.stiffnesses):
            check_non_negative(f"stiffnesses[{i}]", k)
        for i, c in enumerate(self.dampings):
            check_non_negative(f"dampings[{i}]", c)
        if n > 1 and any(k == 0 for k in self.stiffnesses[:-1]):
            raise ParameterError("stiffnesses", self.stiffnesses, "links between masses need a stiffness > 0")
        check_non_negative("static_uplift", self.static_uplift)
        check_plausible("static_uplift", self.static_uplift, 0.0, 5000.0, "N")
        if len(self.aero_coefficients) != 3:
            raise ParameterError("aero_coefficients", self.aero_coefficients, "needs three values (a, b, c)")
        check_positive("contact_stiffness", self.contact_stiffness)
        check_plausible("contact_stiffness", self.contact_stiffness, 100.0, 1e8, "N/m")

    @property
    def n_masses(self) -> int:
        return len(self.masses)

    def aerodynamic_force(self, speed_kmh: float) -> float:
        """Aerodynamic uplift a·v² + b·v + c at speed v (km/h), N."""
        a, b, c = self.aero_coefficients
        return a * speed_kmh**2 + b * speed_kmh + c
