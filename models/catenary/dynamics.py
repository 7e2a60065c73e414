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

:class:`ReferenceStepper` solves the same discrete equations by semi-smooth Newton iterations that
refactorize the tangent matrix (scipy's SuperLU) at every iteration: slow, simple and independent,
it is the check of the fast scheme.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.linalg import blas, lapack
from scipy.sparse.linalg import splu

from models.catenary.assembly import to_banded_upper
from models.catenary.model import CatenaryModel
from models.integrators import GeneralizedAlpha
from models.lcp import _gesv, solve_lcp


def _extension(vec: np.ndarray, dofs: np.ndarray, signs: np.ndarray) -> np.ndarray:
    """Σ signs·vec[dofs] per element (two gathers: faster than a sparse product here)."""
    return vec[..., dofs[:, 0]] * signs[:, 0] + vec[..., dofs[:, 1]] * signs[:, 1]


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
        am, af = c.alpha_m, c.alpha_f
        pm = np.array([(1 - am) * c.c0, (1 - am) * c.c1, (1 - am) * c.c2 - am])
        pc = np.array([(1 - af) * c.d0, -((1 - af) * c.d1 + af), -(1 - af) * c.d2])
        pk = np.array([-af, 0.0, 0.0])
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
        self._element = -1
        self._chunk: tuple[int, int] | None = None
        self._zero_m = np.zeros(m)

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
        elem_dofs = self.model._element_dofs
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
        self._g4t = self._chunk_gt[cols]
        self._btg4 = self._chunk_btg[:, cols]
        self._etg4 = np.where((dofs >= 0)[:, None], self._g4t[:, np.maximum(dofs, 0)].T, 0.0)
        self._element = element

    def _known_rhs(self) -> np.ndarray:
        return self._add_previous_loads(self._mk @ (self._rhs_coef @ self._state).ravel())

    def predict(self, position: float) -> tuple[float, float]:
        """Start the step to t_{n+1}, when the pantograph is at ``position`` (m).

        Returns (wire_free, compliance): the contact wire height at the contact point (m, above its
        support height) if the contact force at t_{n+1} were zero and the piecewise-linear elements
        kept their state, and its rise per newton of upward contact force (m/N)."""
        self._x_free = self._solve(self._known_rhs())
        dofs, n_shape, _, element = self.model.contact_point(position)
        if element != self._element:
            self._enter_element(element, dofs)
        keep = dofs >= 0
        self._shape, self._dofs_next = n_shape, dofs
        self._load_dofs_next, self._shape_kept = dofs[keep], n_shape[keep]
        self._wire_static = z0 = self.model.static_height(position)[0]
        self._wire_free = z0 + float(self._shape_kept @ self._x_free[self._load_dofs_next])
        self._ng = float(n_shape @ self._etg4 @ n_shape)
        ext = self._ext_nl(self._state)                      # δ, δ̇, δ̈ at t_n, shape (3, m)
        self._q = (self._f0_nl + self._damping_nl * (self._h_coef @ ext)
                   + self._kappa_nl * self._ext_nl(self._x_free)) / self._kt
        return self._wire_free, self.w * self._ng

    def solve_penalty(self, head_free: float, head_compliance: float, stiffness: float) -> float:
        """Finish the step with the penalty contact solved implicitly against the pantograph head.

        ``head_free``: head height (m, same datum as the wire) at t_{n+1} with no contact force,
        ``head_compliance``: its drop per newton of contact force (m/N). Returns the force, N."""
        m = self.nonlinear.size
        w = self.w
        btg = self._btg4 @ self._shape
        a_mat = self._lcp
        a_mat[:m, m] = btg
        a_mat[m, :m] = -btg
        a_mat[m, m] = (1.0 / stiffness + head_compliance) / w + self._ng
        q_c = -(head_free - self._wire_free) / w
        if not self._active[:m].any():
            # usual case: every element in its loaded state; try contact on, then contact off
            force = max(0.0, -q_c / a_mat[m, m])
            if m == 0 or np.all(self._q + btg * force >= -1e-12 * max(1.0, float(np.abs(self._q).max()))):
                self._active[m] = force > 0.0
                return self._complete(self._zero_m, force)
        q = np.empty(m + 1)
        q[:m] = self._q
        q[m] = q_c
        z, self._active = solve_lcp(a_mat, q, self._active)
        return self._complete(z[:m], float(z[m]))

    def affine_response(self, force_guess: float) -> tuple[float, float]:
        """The contact wire height at t_{n+1} as an affine function of the contact force there,
        z = z0 + c·F, linearized at ``force_guess`` (the slack state the droppers take under that
        force is kept). Returns (z0, c) in m and m/N; call after :meth:`predict`."""
        m = self.nonlinear.size
        btg = self._btg4 @ self._shape
        q = self._q + btg * force_guess
        if not self._active[:m].any() and (m == 0 or q.min() >= -1e-12 * max(1.0, float(np.abs(q).max()))):
            compliance = self.w * self._ng                   # every element stays in its loaded state
            return self._wire_free, compliance
        z, act = solve_lcp(self._lcp[:m, :m], q, self._active[:m])
        idx = np.flatnonzero(act)
        slope = self._ng
        height = self._wire_free + self.w * self._ng * force_guess
        if idx.size:
            sub = self._lcp.take(idx, axis=0).take(idx, axis=1)
            slope += float(btg[idx] @ _gesv(sub, btg[idx])[2])
            height -= self.w * float(btg[idx] @ z[idx])
        compliance = self.w * slope
        return height - compliance * force_guess, compliance

    def solve_force(self, force: float) -> float:
        """Finish the step with a given upward contact force at t_{n+1} (N)."""
        m = self.nonlinear.size
        q = self._q + (self._btg4 @ self._shape) * force
        z, act = solve_lcp(self._lcp[:m, :m], q, self._active[:m])
        self._active[:m] = act
        return self._complete(z, float(force))

    def _complete(self, lam_nl: np.ndarray, force: float) -> float:
        w = self.w
        x_new = self._x_free
        active = np.flatnonzero(lam_nl)
        if active.size:
            x_new -= w * (self._z[:, active] @ lam_nl[active])
        if force:
            x_new += (w * force) * (self._shape @ self._g4t)
        if active.size or self.lam.any():
            lam = np.zeros(self.bl.n)
            lam[self.nonlinear] = lam_nl
        else:
            lam = self.lam
        self._finish(x_new, lam, force, self._load_dofs_next, self._shape_kept * force)
        self.contact_wire_height = self._wire_static + float(self._shape_kept @ x_new[self._load_dofs_next])
        self.contact_wire_velocity = float(self._shape_kept @ self.v[self._load_dofs_next])
        return force


class ReferenceStepper(StepperBase):
    """Semi-smooth Newton with a refactorized tangent at every iteration (see the module docstring)."""

    def __init__(self, model: CatenaryModel, dt: float, scheme: GeneralizedAlpha,
                 tol: float = 1e-12, max_iter: int = 50):
        super().__init__(model, dt, scheme)
        c = self.coef
        self._k_eff = (c.m_eff * model.M + c.c_eff * model.C + c.k_eff * model.K).tocsc()
        self.tol, self.max_iter = tol, max_iter

    def predict(self, position: float) -> tuple[float, float]:
        self._rhs = self._known_rhs()
        self._position = position
        return float("nan"), float("nan")

    def _iterate(self, contact_law) -> tuple[np.ndarray, np.ndarray, float]:
        return newton_piecewise(self.model, self._k_eff, self._rhs, self.kappa, self._force_offset(),
                                self.w, self._position, contact_law, self.tol, self.max_iter)

    def solve_penalty(self, head_free: float, head_compliance: float, stiffness: float) -> float:
        x, lam, force = self._iterate(penalty_law(head_free, head_compliance, stiffness))
        self._complete(x, lam, force)
        return force

    def solve_force(self, force: float) -> float:
        x, lam, _ = self._iterate(lambda z: (force, 0.0))
        self._complete(x, lam, force)
        return force

    def _complete(self, x: np.ndarray, lam: np.ndarray, force: float) -> None:
        dofs, values = self.model.load_vector(self._position, force)
        self._finish(x, lam, force, dofs, values)
        self.contact_wire_height = self.wire_height(self._position)
        self.contact_wire_velocity = self.model.wire_displacement(self.v, self._position)[0]


def newton_piecewise(model: CatenaryModel, matrix: sp.spmatrix, rhs: np.ndarray, kappa: np.ndarray,
                     offset: np.ndarray, w: float, position: float, contact_law,
                     tol: float = 1e-12, max_iter: int = 50) -> tuple[np.ndarray, np.ndarray, float]:
    """Semi-smooth Newton on R(x) = A x − r + w B λ(x) − w Nᵀ F(x), refactorizing at every iteration.

    F_lin = offset + κ Bᵀx; λ = (1 − r)·max(0, −F_lin); ``contact_law(z_wire)`` returns the contact
    force at the wire height z_wire (m above the support height, at ``position``) and its derivative.
    Returns (x, λ, F).
    """
    bl = model.bilinear
    b = bl.matrix(model.n_dof)
    dofs, n_shape, _, _ = model.contact_point(position)
    keep = dofs >= 0
    nvec = sp.csr_matrix((n_shape[keep], (np.zeros(keep.sum(), dtype=int), dofs[keep])), shape=(1, model.n_dof))
    z0 = model.static_height(position)[0]
    matrix = sp.csc_matrix(matrix)
    x = splu(matrix).solve(rhs)
    scale = max(1.0, float(np.abs(rhs).max()), float(np.abs(offset).max()) if offset.size else 1.0)
    for _ in range(max_iter):
        f_lin = offset + kappa * (b.T @ x)
        slack = f_lin < 0.0
        lam = (1.0 - bl.ratio) * np.where(slack, -f_lin, 0.0)
        force, dforce = contact_law(z0 + float((nvec @ x)[0]))
        residual = matrix @ x - rhs + w * (b @ lam) - w * force * nvec.toarray()[0]
        if np.abs(residual).max() <= tol * scale:
            return x, lam, force
        coeff = np.where(slack, -(1.0 - bl.ratio) * kappa, 0.0)
        tangent = matrix + w * (b @ sp.diags(coeff) @ b.T) - (w * dforce) * (nvec.T @ nvec)
        x = x - splu(sp.csc_matrix(tangent)).solve(residual)
    raise RuntimeError("piecewise-linear Newton iterations did not converge")


def static_equilibrium(model: CatenaryModel, position: float, head_free: float, head_compliance: float,
                       stiffness: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Static equilibrium of the catenary pressed by a pantograph head at ``position``.

    The head rests at ``head_free`` (m above the support height) without contact and drops by
    ``head_compliance`` (m/N) per newton of contact force; penalty stiffness ``stiffness`` (N/m).
    Returns (x, λ, F): displacements from the unloaded static shape, element corrections, force.
    """
    bl = model.bilinear
    return newton_piecewise(model, model.K, np.zeros(model.n_dof), bl.stiffness, bl.static_force.copy(),
                            1.0, position, penalty_law(head_free, head_compliance, stiffness))


def penalty_law(head_free: float, head_compliance: float, stiffness: float):
    """The penalty contact against a head that rests at ``head_free`` without contact and drops by
    ``head_compliance`` per newton, as a function of the wire height: z_wire -> (F, dF/dz_wire)."""
    k_eq = stiffness / (1.0 + stiffness * head_compliance)

    def law(z_wire: float) -> tuple[float, float]:
        gap = head_free - z_wire
        return (k_eq * gap, -k_eq) if gap > 0 else (0.0, 0.0)
    return law
