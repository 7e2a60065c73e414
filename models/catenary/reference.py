"""The reference catenary stepper: the same discrete equations as the fast
:class:`models.catenary.stepper.CatenaryStepper`, solved by semi-smooth Newton iterations that
refactorize the tangent matrix (scipy's SuperLU) at every iteration. Slow, simple and independent:
it is the check of the fast scheme. :func:`newton_piecewise` also finds the coupled static start
(:func:`models.coupling.start.static_equilibrium`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from models.catenary.model import CatenaryModel
from models.catenary.stepper import StepperBase
from models.contact import ContactLaw, penalty_law
from models.integrators import GeneralizedAlpha


class NewtonError(RuntimeError):
    """The piecewise-linear Newton iterations did not converge."""


@dataclass(frozen=True, slots=True)
class ReferencePrediction:
    """The first phase of a reference step: the known right-hand side and the contact position."""

    position: float
    rhs: np.ndarray


class ReferenceStepper(StepperBase):
    """Semi-smooth Newton with a refactorized tangent at every iteration (see the module docstring)."""

    def __init__(self, model: CatenaryModel, dt: float, scheme: GeneralizedAlpha,
                 tol: float = 1e-12, max_iter: int = 50):
        super().__init__(model, dt, scheme)
        c = self.coef
        self._k_eff = (c.m_eff * model.M + c.c_eff * model.C + c.k_eff * model.K).tocsc()
        self.tol, self.max_iter = tol, max_iter

    def predict(self, position: float) -> ReferencePrediction:
        return ReferencePrediction(position, self._known_rhs())

    def _iterate(self, p: ReferencePrediction, contact_law: ContactLaw) -> tuple[np.ndarray, np.ndarray, float]:
        return newton_piecewise(self.model, self._k_eff, p.rhs, self.kappa, self._force_offset(),
                                self.w, p.position, contact_law, self.tol, self.max_iter)

    def solve_penalty(self, prediction: ReferencePrediction, head_free: float, head_compliance: float,
                      stiffness: float) -> float:
        x, lam, force = self._iterate(prediction, penalty_law(head_free, head_compliance, stiffness))
        self._complete(prediction.position, x, lam, force)
        return force

    def solve_force(self, prediction: ReferencePrediction, force: float) -> float:
        x, lam, _ = self._iterate(prediction, lambda z: (force, 0.0))
        self._complete(prediction.position, x, lam, force)
        return force

    def _complete(self, position: float, x: np.ndarray, lam: np.ndarray, force: float) -> None:
        dofs, values = self.model.load_vector(position, force)
        self._finish(x, lam, force, dofs, values)
        self.contact_wire_height = self.wire_height(position)
        self.contact_wire_velocity = self.model.wire_displacement(self.v, position)[0]


def newton_piecewise(model: CatenaryModel, matrix: sp.spmatrix, rhs: np.ndarray, kappa: np.ndarray,
                     offset: np.ndarray, w: float, position: float, contact_law: ContactLaw,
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
    raise NewtonError(f"piecewise-linear Newton iterations did not converge in {max_iter} iterations")
