"""Model-agnostic second-order time integration: the generalized-α family.

For ``M a + C v + K x = f(t)`` with a fixed step dt and time t_n = t0 + n·dt, the generalized-α
method (Chung & Hulbert 1993) enforces equilibrium at intermediate points::

    M a_{n+1-αm} + C v_{n+1-αf} + K x_{n+1-αf} = f(t_{n+1-αf}),      y_{n+1-α} = (1-α) y_{n+1} + α y_n
    x_{n+1} = x_n + dt v_n + dt² [(1/2 - β) a_n + β a_{n+1}]
    v_{n+1} = v_n + dt [(1 - γ) a_n + γ a_{n+1}]

Choices of (αm, αf, β, γ) and what they give (linear analysis):

=====================================  ==========================  ==========  =================
scheme                                 parameters                  order       high-frequency
=====================================  ==========================  ==========  =================
Newmark average acceleration           αm = αf = 0, β = 1/4,       2           no dissipation;
(trapezoidal rule)                     γ = 1/2                                 conserves energy
generalized-α, spectral radius ρ∞      αm = (2ρ∞-1)/(ρ∞+1),        2           amplification ρ∞
(:meth:`GeneralizedAlpha.from_rho_inf`) αf = ρ∞/(ρ∞+1),                        at dt·ω → ∞
                                       γ = 1/2 - αm + αf,
                                       β = (1 - αm + αf)²/4
=====================================  ==========================  ==========  =================

Both are unconditionally stable. The simulator's default is generalized-α with ρ∞ = 0.9: second
order, low-frequency response (the 0–20 Hz band of the contact force) practically undamped, while
the spurious high-frequency content from the stiff dropper and penalty springs decays by 10 % a
step. ρ∞ = 1 gives αm = αf = 1/2, the midpoint form of the trapezoidal rule.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu


@dataclass(frozen=True)
class GeneralizedAlpha:
    """Parameters (αm, αf, β, γ) of a generalized-α scheme."""

    alpha_m: float
    alpha_f: float
    beta: float
    gamma: float

    @classmethod
    def from_rho_inf(cls, rho_inf: float) -> GeneralizedAlpha:
        """Chung–Hulbert parameters for the spectral radius ρ∞ ∈ [0, 1] at infinite frequency."""
        if not 0.0 <= rho_inf <= 1.0:
            raise ValueError(f"rho_inf = {rho_inf!r}: must lie in [0, 1]")
        am = (2 * rho_inf - 1) / (rho_inf + 1)
        af = rho_inf / (rho_inf + 1)
        gamma = 0.5 - am + af
        return cls(am, af, 0.25 * (1 - am + af) ** 2, gamma)

    @classmethod
    def newmark(cls, beta: float = 0.25, gamma: float = 0.5) -> GeneralizedAlpha:
        """Plain Newmark (αm = αf = 0); the default is the average-acceleration rule."""
        return cls(0.0, 0.0, beta, gamma)

    def coefficients(self, dt: float) -> StepCoefficients:
        return StepCoefficients(self, dt)


class StepCoefficients:
    """Constants of one step size.

    a_{n+1} = c0 (x_{n+1} - x_n) - c1 v_n - c2 a_n;  v_{n+1} = d0 (x_{n+1} - x_n) + d1 v_n + d2 a_n.
    The step solves ``(m_eff M + c_eff C + k_eff K) x_{n+1} = rhs`` with the right-hand side of
    :meth:`rhs_parts`.
    """

    def __init__(self, scheme: GeneralizedAlpha, dt: float):
        am, af, b, g = scheme.alpha_m, scheme.alpha_f, scheme.beta, scheme.gamma
        self.scheme, self.dt = scheme, dt
        self.alpha_m, self.alpha_f = am, af
        self.c0, self.c1, self.c2 = 1 / (b * dt**2), 1 / (b * dt), 1 / (2 * b) - 1
        self.d0, self.d1, self.d2 = g / (b * dt), 1 - g / b, dt * (1 - g / (2 * b))
        self.m_eff = (1 - am) * self.c0
        self.c_eff = (1 - af) * self.d0
        self.k_eff = 1 - af
        #: weight of forces at t_{n+1} (the rest, αf, is at t_n)
        self.force_weight = 1 - af

    def rhs_matrix(self) -> np.ndarray:
        """R (3 × 3) with [pm, pc, pk] = R·[x, v, a] and rhs = f_{n+1-αf} + M pm + C pc + K pk:
        the one statement of the scheme's right-hand side, used by every stepper."""
        am, af = self.alpha_m, self.alpha_f
        return np.array([[(1 - am) * self.c0, (1 - am) * self.c1, (1 - am) * self.c2 - am],
                         [(1 - af) * self.d0, -((1 - af) * self.d1 + af), -(1 - af) * self.d2],
                         [-af, 0.0, 0.0]])

    def rhs_parts(self, x: np.ndarray, v: np.ndarray, a: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectors (pm, pc, pk) = R·[x, v, a] (:meth:`rhs_matrix`)."""
        r = self.rhs_matrix()
        pm, pc, pk = (r[i, 0] * x + r[i, 1] * v + r[i, 2] * a for i in range(3))
        return pm, pc, pk

    def update(self, x_new: np.ndarray, x: np.ndarray, v: np.ndarray, a: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and acceleration at t_{n+1} from the new displacement."""
        dx = x_new - x
        return self.d0 * dx + self.d1 * v + self.d2 * a, self.c0 * dx - self.c1 * v - self.c2 * a


class LinearIntegrator:
    """Fixed-step integration of a linear system ``M a + C v + K x = f(t)``.

    M, C, K: sparse or dense (n × n); ``load(t)`` returns f (n,). Time is t0 + n·dt.
    The initial acceleration is made consistent with the equation of motion.
    """

    def __init__(self, M, C, K, dt: float, scheme: GeneralizedAlpha, load=None, t0: float = 0.0):
        self.M, self.C, self.K = (sp.csr_matrix(A) for A in (M, C, K))
        self.coef = scheme.coefficients(dt)
        self.dt, self.t0, self.step_index = dt, t0, 0
        self.load = load if load is not None else (lambda t: np.zeros(self.M.shape[0]))
        c = self.coef
        self._lu = splu((c.m_eff * self.M + c.c_eff * self.C + c.k_eff * self.K).tocsc())
        n = self.M.shape[0]
        self.x, self.v, self.a = np.zeros(n), np.zeros(n), np.zeros(n)

    @property
    def time(self) -> float:
        return self.t0 + self.step_index * self.dt

    def set_state(self, x: np.ndarray, v: np.ndarray) -> None:
        """Set displacement and velocity; the acceleration follows from the equation of motion."""
        self.x, self.v = np.array(x, dtype=float), np.array(v, dtype=float)
        rhs = self.load(self.time) - self.C @ self.v - self.K @ self.x
        self.a = splu(self.M.tocsc()).solve(rhs)

    def step(self) -> None:
        c = self.coef
        t_next = self.t0 + (self.step_index + 1) * self.dt
        f = c.force_weight * self.load(t_next) + c.alpha_f * self.load(self.time)
        pm, pc, pk = c.rhs_parts(self.x, self.v, self.a)
        x_new = self._lu.solve(f + self.M @ pm + self.C @ pc + self.K @ pk)
        self.v, self.a = c.update(x_new, self.x, self.v, self.a)
        self.x = x_new
        self.step_index += 1

    def energy(self) -> float:
        """Kinetic plus strain energy ½vᵀMv + ½xᵀKx, J."""
        return 0.5 * float(self.v @ (self.M @ self.v) + self.x @ (self.K @ self.x))
