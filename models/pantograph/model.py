"""An N-mass pantograph chain and its fixed-step integrator.

Displacements q_i (m, upward) of the masses are measured from the working position, where the head
is at the reference height and every spring carries its share of the net static uplift::

    M q̈ + C q̇ + K q = e_N (F_up + k_N z_b + c_N ż_b) − e_1 F_c

with M = diag(m), K and C the chain of links (link i joins mass i and i+1; link N joins the lowest
mass to the car roof, whose motion is z_b), F_up the static plus aerodynamic uplift, F_c the
contact force on the head. In static equilibrium F_c = F_up − k_N q_N.
"""
from __future__ import annotations

import numpy as np

from models.integrators import GeneralizedAlpha
from models.pantograph.params import PantographParams


def chain_matrix(values: tuple[float, ...]) -> np.ndarray:
    """Matrix of a chain of links, link i between masses i and i+1, the last one to ground."""
    n = len(values)
    out = np.zeros((n, n))
    for i, k in enumerate(values):
        out[i, i] += k
        if i + 1 < n:
            out[i + 1, i + 1] += k
            out[i, i + 1] -= k
            out[i + 1, i] -= k
    return out


class PantographModel:
    """Matrices and forces of the chain (see the module docstring)."""

    def __init__(self, params: PantographParams):
        self.params = params
        self.n = params.n_masses
        self.M = np.diag(np.asarray(params.masses, dtype=float))
        self.K = chain_matrix(params.stiffnesses)
        self.C = chain_matrix(params.dampings)

    def uplift(self, speed_kmh: float) -> float:
        """Static plus aerodynamic uplift, N."""
        return self.params.static_uplift + self.params.aerodynamic_force(speed_kmh)

    def load(self, uplift: float, base_displacement: float = 0.0, base_velocity: float = 0.0) -> np.ndarray:
        """External force vector without the contact force, N."""
        f = np.zeros(self.n)
        f[-1] = uplift + self.params.stiffnesses[-1] * base_displacement + self.params.dampings[-1] * base_velocity
        return f

    def static_response(self, load: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Static displacement under ``load`` with no contact, and the static influence of a unit
        downward contact force on the head: (q_free, dq/dF)."""
        e1 = np.zeros(self.n)
        e1[0] = 1.0
        sol = np.linalg.solve(self.K, np.stack([load, -e1], axis=1))
        return sol[:, 0], sol[:, 1]

    def natural_frequencies(self) -> np.ndarray:
        """Undamped natural frequencies of the free chain (no contact), Hz."""
        w2 = np.linalg.eigvals(np.linalg.solve(self.M, self.K)).real
        return np.sqrt(np.sort(np.clip(w2, 0.0, None))) / (2 * np.pi)


class PantographStepper:
    """Generalized-α integration of the chain, split so that the contact force can be solved
    implicitly by the caller: :meth:`predict` gives the head position at t_{n+1} as an affine
    function of the contact force there, :meth:`finish` completes the step with that force."""

    def __init__(self, model: PantographModel, dt: float, scheme: GeneralizedAlpha):
        self.model = model
        self.coef = scheme.coefficients(dt)
        c = self.coef
        k_eff = c.m_eff * model.M + c.c_eff * model.C + c.k_eff * model.K
        self._k_eff_inv = np.linalg.inv(k_eff)
        #: head displacement per unit downward contact force at t_{n+1}, m/N
        self.compliance = c.force_weight * self._k_eff_inv[0, 0]
        n = model.n
        # K_eff⁻¹·(M pm + C pc + K pk) as one (n × 3n) matrix acting on [q, v, a]
        pm, pc, pk = c.rhs_matrix()
        self._free_matrix = self._k_eff_inv @ np.hstack(
            [pm[j] * model.M + pc[j] * model.C + pk[j] * model.K for j in range(3)])
        self.q, self.v, self.a = np.zeros(n), np.zeros(n), np.zeros(n)
        self.load_now = np.zeros(n)
        self.force_now = 0.0
        self._free = np.zeros(n)

    def set_state(self, q: np.ndarray, v: np.ndarray, load: np.ndarray, contact_force: float) -> None:
        """Set the state at the current time; the acceleration follows from the equation of motion."""
        m = self.model
        self.q, self.v = np.array(q, float), np.array(v, float)
        f = load.copy()
        f[0] -= contact_force
        self.a = np.asarray(np.linalg.solve(m.M, f - m.C @ self.v - m.K @ self.q), dtype=float)
        self.load_now, self.force_now = load.copy(), float(contact_force)

    def predict(self, load_next: np.ndarray) -> float:
        """Head displacement at t_{n+1} if the contact force there were zero, m."""
        c = self.coef
        f = c.force_weight * load_next + c.alpha_f * self.load_now
        f[0] -= c.alpha_f * self.force_now
        self._load_next = load_next
        self._free = self._k_eff_inv @ f + self._free_matrix @ np.concatenate([self.q, self.v, self.a])
        return float(self._free[0])

    def finish(self, contact_force: float) -> None:
        """Complete the step with the contact force at t_{n+1} (N, pushing the head down)."""
        c = self.coef
        q_new = self._free - c.force_weight * contact_force * self._k_eff_inv[:, 0]
        self.v, self.a = c.update(q_new, self.q, self.v, self.a)
        self.q = q_new
        self.load_now, self.force_now = self._load_next, float(contact_force)

    def get_state(self) -> dict:
        return {"q": self.q.copy(), "v": self.v.copy(), "a": self.a.copy(),
                "load_now": self.load_now.copy(), "force_now": self.force_now}

    def restore(self, state: dict) -> None:
        self.q, self.v, self.a = state["q"].copy(), state["v"].copy(), state["a"].copy()
        self.load_now, self.force_now = state["load_now"].copy(), state["force_now"]
