"""Fixed-step dynamics of the catenary with tension-only droppers and a moving contact load.

One step of the generalized-α scheme (:mod:`models.integrators`) solves

    K_eff x_{n+1} = r_n − w Σ_e b_e λ_e + w Nᵀ(x_p) F,        w = 1 − αf

where r_n holds everything known at t_n, λ_e = F_e − F_e^lin ≥ 0 is the correction of each
piecewise-linear element (non-zero only while a dropper is slack or a support unloaded, see
:mod:`models.catenary.model`) and F the contact force at the pantograph position x_p.

:class:`CatenaryStepper` factorizes K_eff once (banded Cholesky) with every element in its loaded
state, and never again: the corrections enter through precomputed influence vectors
Z = K_eff⁻¹B (Woodbury / capacitance method) and the moving load through K_eff⁻¹ applied to the
four DOFs of the element under the pantograph (recomputed only when the pantograph enters a new
element). The unknowns λ and F then solve a small linear complementarity problem
(:mod:`models.lcp`) whose matrix is the capacitance matrix BᵀZ bordered by the contact terms.

A step has two phases. :meth:`CatenaryStepper.predict` returns a :class:`StepPrediction` (the
force-free solution at t_{n+1} and what the finishing call needs of the contact point); one
finishing call then takes it: :meth:`~CatenaryStepper.solve_penalty` (contact solved with the
pantograph head, the monolithic solver), :meth:`~CatenaryStepper.solve_force` (a given force, the
co-simulation slave); :meth:`~CatenaryStepper.affine_response` reads the affine model of the wire
height from a prediction without finishing the step. The refactorizing check of this scheme is
:class:`models.catenary.reference.ReferenceStepper`.
"""
from __future__ import annotations

from functools import cached_property
from typing import Any, NamedTuple, Protocol, TypeVar

import numpy as np
import scipy.sparse as sp
from scipy.linalg import blas, lapack

from models.catenary.assembly import to_banded_upper
from models.catenary.model import CatenaryModel
from models.contact import contact_flexibility
from models.integrators import GeneralizedAlpha
from models.lcp import solve_lcp, solve_linear


def _extension(vec: np.ndarray, dofs: np.ndarray, signs: np.ndarray) -> np.ndarray:
    """Σ signs·vec[dofs] per element (two gathers: faster than a sparse product here)."""
    return vec[..., dofs[:, 0]] * signs[:, 0] + vec[..., dofs[:, 1]] * signs[:, 1]


class StepPrediction(NamedTuple):
    """The first phase of a step to t_{n+1} (:meth:`CatenaryStepper.predict`), taken by one
    finishing call: its ``x_free`` array becomes the new state in place. (An immutable named tuple:
    made every step, it is four times cheaper to build than a frozen dataclass.)

    position: pantograph position at t_{n+1}, m; x_free: DOF vector at t_{n+1} with no contact
    force and the piecewise-linear elements in their state at t_n; shape, load_dofs, shape_kept:
    Hermite values of the contact point on its element's four DOFs, and those of the unconstrained
    DOFs; wire_static, wire_free: contact wire height at the contact point (m above its support
    height) in the static state and in x_free; ng: N·K_eff⁻¹·Nᵀ at the contact point, m/N;
    q: the complementarity offsets of the switching elements at zero contact force (q / w, N);
    g4t, btg4: influence rows K_eff⁻¹ of the element's DOFs, and their extensions Bᵀ·K_eff⁻¹.
    """

    position: float
    x_free: np.ndarray
    shape: np.ndarray
    load_dofs: np.ndarray
    shape_kept: np.ndarray
    wire_static: float
    wire_free: float
    ng: float
    q: np.ndarray
    g4t: np.ndarray
    btg4: np.ndarray


P = TypeVar("P")


class Stepper(Protocol[P]):
    """What the solvers need of a catenary stepper (the fast one and the reference one)."""

    x: np.ndarray
    lam: np.ndarray
    contact_force: float
    contact_wire_height: float
    contact_wire_velocity: float

    def set_static_state(self, x: np.ndarray, lam: np.ndarray, force: float, position: float) -> None: ...
    def predict(self, position: float) -> P: ...
    def solve_penalty(self, prediction: P, head_free: float, head_compliance: float, stiffness: float) -> float: ...
    def solve_force(self, prediction: P, force: float) -> float: ...
    def element_forces(self) -> np.ndarray: ...
    def get_state(self) -> dict[str, Any]: ...
    def restore(self, state: dict[str, Any]) -> None: ...


class StepperBase:
    """State and bookkeeping shared by the fast and the reference steppers.

    State at t_n: x, v, a (DOF vectors), lam (corrections λ of the piecewise-linear elements), and
    the contact load applied at t_n (its DOFs and consistent nodal values).
    """

    def __init__(self, model: CatenaryModel, dt: float, scheme: GeneralizedAlpha):
        self.model = model
        self.dt = dt
        self.coef = scheme.coefficients(dt)
        c = self.coef
        self.w = c.force_weight
        bl = model.bilinear
        self.nonlinear = np.flatnonzero(bl.ratio < 1.0)   # elements that can switch branch
        self.bl = bl
        self.kappa = bl.stiffness + bl.damping * c.d0        # dF_lin/dδ_{n+1}
        n = model.n_dof
        self.x, self.v, self.a = np.zeros(n), np.zeros(n), np.zeros(n)
        self.lam = np.zeros(bl.n)
        self.load_dofs = np.zeros(0, dtype=np.int64)
        self.load_values = np.zeros(0)
        self.contact_force = 0.0
        #: contact wire height (m above its support height) and vertical velocity (m/s) at the
        #: contact point at t_n
        self.contact_wire_height = float("nan")
        self.contact_wire_velocity = float("nan")
        self._alpha, self._beta = model.rayleigh
        safe = np.where(bl.dofs >= 0, bl.dofs, 0)
        self._bl_dofs = safe
        self._bl_signs = bl.signs * (bl.dofs >= 0)

    # ---- element forces -------------------------------------------------------------------------
    def _ext(self, vec: np.ndarray) -> np.ndarray:
        """δ = Bᵀvec for every piecewise-linear element (last axis of ``vec`` is the DOF axis)."""
        return _extension(vec, self._bl_dofs, self._bl_signs)

    def _scatter_corrections(self, rhs: np.ndarray, lam: np.ndarray, weight: float) -> None:
        """rhs −= weight·B·λ, touching only the elements with λ ≠ 0."""
        idx = np.flatnonzero(lam)
        if idx.size:
            # no two elements share a DOF (a support's unused slot points at DOF 0 with sign 0)
            for col in (0, 1):
                rhs[self._bl_dofs[idx, col]] -= weight * self._bl_signs[idx, col] * lam[idx]

    def _force_offset(self) -> np.ndarray:
        """A with F_lin_{n+1} = A + κ δ_{n+1} (the known part, from the state at t_n)."""
        c = self.coef
        h = -c.d0 * self._ext(self.x) + c.d1 * self._ext(self.v) + c.d2 * self._ext(self.a)
        return self.bl.static_force + self.bl.damping * h

    def element_forces(self) -> np.ndarray:
        """Force of every piecewise-linear element at t_n (dropper tension, support load), N."""
        bl = self.bl
        lin = bl.static_force + bl.stiffness * self._ext(self.x) + bl.damping * self._ext(self.v)
        return lin + self.lam

    def _known_rhs(self) -> np.ndarray:
        """r_n: the right-hand side without the t_{n+1} parts of the corrections and contact load."""
        c, m = self.coef, self.model
        pm, pc, pk = c.rhs_parts(self.x, self.v, self.a)
        return self._add_previous_loads(m.M @ pm + m.C @ pc + m.K @ pk)

    def _add_previous_loads(self, rhs: np.ndarray) -> np.ndarray:
        """Add the t_n share (αf) of the corrections and of the contact load."""
        af = self.coef.alpha_f
        if af:
            self._scatter_corrections(rhs, self.lam, af)
            rhs[self.load_dofs] += af * self.load_values   # the four DOFs of one element: distinct
        return rhs

    @cached_property
    def _b_matrix(self) -> sp.csr_matrix:
        """B, the n × ne matrix of the element directions."""
        return self.bl.matrix(self.model.n_dof)

    def _finish(self, x_new: np.ndarray, lam: np.ndarray, force: float, load_dofs: np.ndarray,
                load_values: np.ndarray) -> None:
        self.v, self.a = self.coef.update(x_new, self.x, self.v, self.a)
        self.x = x_new
        self.lam = lam
        self.contact_force = force
        self.load_dofs, self.load_values = load_dofs, load_values

    def get_state(self) -> dict:
        """A deep copy of the state (for save/restore)."""
        return {"x": self.x.copy(), "v": self.v.copy(), "a": self.a.copy(), "lam": self.lam.copy(),
                "load_dofs": self.load_dofs.copy(), "load_values": self.load_values.copy(),
                "contact_force": self.contact_force, "contact_wire_height": self.contact_wire_height,
                "contact_wire_velocity": self.contact_wire_velocity}

    def restore(self, state: dict) -> None:
        self.x, self.v, self.a = state["x"].copy(), state["v"].copy(), state["a"].copy()
        self.lam = state["lam"].copy()
        self.load_dofs, self.load_values = state["load_dofs"].copy(), state["load_values"].copy()
        self.contact_force = state["contact_force"]
        self.contact_wire_height = state["contact_wire_height"]
        self.contact_wire_velocity = state["contact_wire_velocity"]

    def set_static_state(self, x: np.ndarray, lam: np.ndarray, force: float, position: float) -> None:
        """Start at rest in a static equilibrium (x, corrections λ, contact force at ``position``)."""
        self.x = np.array(x, float)
        self.v = np.zeros_like(self.x)
        self.a = np.zeros_like(self.x)
        self.lam = np.array(lam, float)
        self.contact_force = float(force)
        self.load_dofs, self.load_values = self.model.load_vector(position, force)
        self.contact_wire_height = self.wire_height(position)
        self.contact_wire_velocity = 0.0

    def wire_height(self, position: float) -> float:
        """Contact wire height above its support height at ``position`` and t_n, m."""
        return self.model.static_height(position)[0] + self.model.wire_displacement(self.x, position)[0]


class CatenaryStepper(StepperBase):
    """The fast stepper (see the module docstring).

    Hot-path layout: the state is one (3, n) array S = [x, v, a], so that the known right-hand side
    is a (2 × 3)·S product followed by one sparse product with [M K], and the velocity/acceleration
    update a single (2 × 3)·S product.
    """

    def __init__(self, model: CatenaryModel, dt: float, scheme: GeneralizedAlpha):
        super().__init__(model, dt, scheme)
        c = self.coef
        n = model.n_dof
        k_eff = (c.m_eff * model.M + c.c_eff * model.C + c.k_eff * model.K).tocsr()
        coo = sp.triu(k_eff).tocoo()
        self.half_bandwidth = int((coo.col - coo.row).max()) if coo.nnz else 0
        chol, info = lapack.dpbtrf(to_banded_upper(k_eff, self.half_bandwidth))
        if info != 0:
            raise np.linalg.LinAlgError(f"effective matrix not positive definite (dpbtrf info {info})")
        self._chol = chol
        # K_eff = UᵀU = Wᵀ D² W with W = D⁻¹U unit upper triangular (D = diag U): a one-vector
        # solve is then two unit-diagonal banded solves and a scaling, with no division on the
        # latency-bound recurrences (about a third faster than dpbtrs here)
        kd = self.half_bandwidth
        rows = np.arange(n)[None, :] - kd + np.arange(kd + 1)[:, None]     # row index of each stored entry
        diag = chol[kd]
        self._unit_chol = np.asfortranarray(np.where(rows >= 0, chol / diag[np.maximum(rows, 0)], 0.0))
        self._inv_diag2 = 1.0 / diag ** 2
        # r_n = M·pm + C·pc + K·pk with (pm, pc, pk) linear in (x, v, a) and C = αM + βK
        pm, pc, pk = c.rhs_matrix()
        # rhs = [M K]·(coef·S): one small dense product, then one sparse product
        self._rhs_coef = np.stack([pm + self._alpha * pc, pk + self._beta * pc])
        self._mk = sp.hstack([model.M, model.K]).tocsr()
        self._update = np.array([[c.d0, c.d1, c.d2], [c.c0, -c.c1, -c.c2]])
        self._state = np.zeros((3, n))
        self._bind()
        # piecewise-linear elements: influence vectors Z = K_eff⁻¹B and capacitance matrix BᵀZ
        nl = self.nonlinear
        b_nl = self._b_matrix[:, nl]
        self._bt_nl = b_nl.T.tocsr()
        self._z = np.asfortranarray(self._solve(b_nl.toarray())) if nl.size else np.zeros((n, 0))
        self._h = (b_nl.T @ self._z) if nl.size else np.zeros((0, 0))
        # F_lin_{n+1} = F0 + c·(−d0 δ_n + d1 δ̇_n + d2 δ̈_n) + κ δ_{n+1}
        self._h_coef = np.array([-c.d0, c.d1, c.d2])
        self._damping_nl = self.bl.damping[nl]
        self._nl_dofs, self._nl_signs = self._bl_dofs[nl], self._bl_signs[nl]
        self._f0_nl = self.bl.static_force[nl]
        self._kappa_nl = self.kappa[nl]
        kt = self.w * self._kappa_nl
        self._kt = kt
        m = nl.size
        self._lcp = np.zeros((m + 1, m + 1), order="F")
        self._lcp[:m, :m] = np.diag(1.0 / (kt * (1.0 - self.bl.ratio[nl]))) - self._h
        self._active = np.zeros(m + 1, dtype=bool)
        self._zero_m = np.zeros(m)
        # influence columns of the contact-wire elements around the pantograph (_load_chunk), and
        # those of the element under it (_enter_element)
        self._chunk: tuple[int, int] | None = None
        self._chunk_gt = np.zeros((0, n))
        self._chunk_btg = np.zeros((m, 0))
        self._col_of = np.zeros(0, dtype=np.int64)
        self._element = -1
        self._elem_g = np.zeros((4, n))
        self._elem_btg = np.zeros((m, 4))
        self._elem_etg = np.zeros((4, 4))

    def _ext_nl(self, vec: np.ndarray) -> np.ndarray:
        """Bᵀvec for the switching elements; ``vec`` of shape (n,) or (3, n)."""
        return _extension(vec, self._nl_dofs, self._nl_signs)

    def _bind(self) -> None:
        self.x, self.v, self.a = self._state[0], self._state[1], self._state[2]

    def _finish(self, x_new, lam, force, load_dofs, load_values) -> None:
        state = np.empty_like(self._state)
        self._state[0] = x_new - self._state[0]            # dx, in place: the old x is not needed
        np.dot(self._update, self._state, out=state[1:])
        state[0] = x_new
        self._state = state
        self._bind()
        self.lam, self.contact_force = lam, force
        self.load_dofs, self.load_values = load_dofs, load_values

    def get_state(self) -> dict:
        state = super().get_state()
        state["active"] = self._active.copy()           # the complementarity warm start
        return state

    def restore(self, state: dict) -> None:
        super().restore(state)
        self._active = state["active"].copy()
        self._state = np.stack([self.x, self.v, self.a])
        self._bind()

    def set_static_state(self, x, lam, force, position) -> None:
        super().set_static_state(x, lam, force, position)
        self._state = np.stack([self.x, self.v, self.a])
        self._bind()

    def _solve(self, rhs: np.ndarray) -> np.ndarray:
        if rhs.ndim == 1:
            z = blas.dtbsv(self.half_bandwidth, self._unit_chol, rhs, trans=1, diag=1)
            z *= self._inv_diag2
            return blas.dtbsv(self.half_bandwidth, self._unit_chol, z, trans=0, diag=1, overwrite_x=1)
        x, info = lapack.dpbtrs(self._chol, rhs)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded solve failed (dpbtrs info {info})")
        return x

    #: contact-wire elements whose influence columns are computed together
    CHUNK = 64

    def _load_chunk(self, element: int) -> None:
        """Influence columns K_eff⁻¹e_j of every contact-wire DOF of the elements
        [element, element + CHUNK), in one multi-right-hand-side solve."""
        n = self.model.n_dof
        elem_dofs = self.model.element_dofs
        lo, hi = element, min(element + self.CHUNK, elem_dofs.shape[0])
        cols = np.unique(elem_dofs[lo:hi])
        cols = cols[cols >= 0]
        unit = np.zeros((n, cols.size), order="F")
        unit[cols, np.arange(cols.size)] = 1.0
        g = self._solve(unit)
        self._chunk = (lo, hi)
        self._chunk_gt = np.vstack([np.ascontiguousarray(g.T), np.zeros((1, n))])   # last row: zero
        self._chunk_btg = np.hstack([np.asarray(self._bt_nl @ g), np.zeros((self._bt_nl.shape[0], 1))])
        self._col_of = np.full(n + 1, cols.size, dtype=np.int64)                    # -1 maps to the zero row
        self._col_of[cols] = np.arange(cols.size)

    def _enter_element(self, element: int, dofs: np.ndarray) -> None:
        if self._chunk is None or not self._chunk[0] <= element < self._chunk[1]:
            self._load_chunk(element)
        cols = self._col_of[dofs]                      # dof -1 -> index n -> the zero row
        self._elem_g = g4t = self._chunk_gt[cols]
        self._elem_btg = self._chunk_btg[:, cols]
        self._elem_etg = np.where((dofs >= 0)[:, None], g4t[:, np.maximum(dofs, 0)].T, 0.0)
        self._element = element

    def _known_rhs(self) -> np.ndarray:
        return self._add_previous_loads(self._mk @ (self._rhs_coef @ self._state).ravel())

    def predict(self, position: float) -> StepPrediction:
        """Start the step to t_{n+1}, when the pantograph is at ``position`` (m).

        The prediction's ``wire_free`` is the contact wire height at the contact point (m, above
        its support height) if the contact force at t_{n+1} were zero and the piecewise-linear
        elements kept their state; ``w·ng`` its rise per newton of upward contact force (m/N)."""
        x_free = self._solve(self._known_rhs())
        dofs, n_shape, _, element = self.model.contact_point(position)
        if element != self._element:
            self._enter_element(element, dofs)
        keep = dofs >= 0
        load_dofs, shape_kept = dofs[keep], n_shape[keep]
        z0 = self.model.static_height(position)[0]
        ext = self._ext_nl(self._state)                      # δ, δ̇, δ̈ at t_n, shape (3, m)
        q = (self._f0_nl + self._damping_nl * (self._h_coef @ ext)
             + self._kappa_nl * self._ext_nl(x_free)) / self._kt
        return StepPrediction(position, x_free, n_shape, load_dofs, shape_kept, z0,
                              z0 + float(shape_kept @ x_free[load_dofs]),
                              float(n_shape @ self._elem_etg @ n_shape), q, self._elem_g, self._elem_btg)

    def solve_penalty(self, prediction: StepPrediction, head_free: float, head_compliance: float,
                      stiffness: float) -> float:
        """Finish the step with the penalty contact solved implicitly against the pantograph head.

        ``head_free``: head height (m, same datum as the wire) at t_{n+1} with no contact force,
        ``head_compliance``: its drop per newton of contact force (m/N). Returns the force, N."""
        p = prediction
        m = self.nonlinear.size
        w = self.w
        btg = p.btg4 @ p.shape
        a_mat = self._lcp
        a_mat[:m, m] = btg
        a_mat[m, :m] = -btg
        a_mat[m, m] = contact_flexibility(head_compliance, stiffness) / w + p.ng
        q_c = -(head_free - p.wire_free) / w
        if not self._active[:m].any():
            # usual case: every element in its loaded state; try contact on, then contact off
            force = max(0.0, -q_c / a_mat[m, m])
            if m == 0 or np.all(p.q + btg * force >= -1e-12 * max(1.0, float(np.abs(p.q).max()))):
                self._active[m] = force > 0.0
                return self._complete(p, self._zero_m, force)
        q = np.empty(m + 1)
        q[:m] = p.q
        q[m] = q_c
        z, self._active = solve_lcp(a_mat, q, self._active)
        return self._complete(p, z[:m], float(z[m]))

    def affine_response(self, prediction: StepPrediction, force_guess: float) -> tuple[float, float]:
        """The contact wire height at t_{n+1} as an affine function of the contact force there,
        z = z0 + c·F, linearized at ``force_guess`` (the slack state the droppers take under that
        force is kept). Returns (z0, c) in m and m/N; leaves the prediction untaken."""
        p = prediction
        m = self.nonlinear.size
        btg = p.btg4 @ p.shape
        q = p.q + btg * force_guess
        if not self._active[:m].any() and (m == 0 or q.min() >= -1e-12 * max(1.0, float(np.abs(q).max()))):
            compliance = self.w * p.ng                   # every element stays in its loaded state
            return p.wire_free, compliance
        z, act = solve_lcp(self._lcp[:m, :m], q, self._active[:m])
        idx = np.flatnonzero(act)
        slope = p.ng
        height = p.wire_free + self.w * p.ng * force_guess
        if idx.size:
            sub = self._lcp.take(idx, axis=0).take(idx, axis=1)
            slope += float(btg[idx] @ solve_linear(sub, btg[idx]))
            height -= self.w * float(btg[idx] @ z[idx])
        compliance = self.w * slope
        return height - compliance * force_guess, compliance

    def solve_force(self, prediction: StepPrediction, force: float) -> float:
        """Finish the step with a given upward contact force at t_{n+1} (N)."""
        p = prediction
        m = self.nonlinear.size
        q = p.q + (p.btg4 @ p.shape) * force
        z, act = solve_lcp(self._lcp[:m, :m], q, self._active[:m])
        self._active[:m] = act
        return self._complete(p, z, float(force))

    def _complete(self, p: StepPrediction, lam_nl: np.ndarray, force: float) -> float:
        w = self.w
        x_new = p.x_free
        active = np.flatnonzero(lam_nl)
        if active.size:
            x_new -= w * (self._z[:, active] @ lam_nl[active])
        if force:
            x_new += (w * force) * (p.shape @ p.g4t)
        if active.size or self.lam.any():
            lam = np.zeros(self.bl.n)
            lam[self.nonlinear] = lam_nl
        else:
            lam = self.lam
        self._finish(x_new, lam, force, p.load_dofs, p.shape_kept * force)
        self.contact_wire_height = p.wire_static + float(p.shape_kept @ x_new[p.load_dofs])
        self.contact_wire_velocity = float(p.shape_kept @ self.v[p.load_dofs])
        return force
