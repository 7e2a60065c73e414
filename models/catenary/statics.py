"""Static shape finding.

The contact wire must hang at its design heights (support height minus presag) at every dropper
and, by default, at every registration point: the contact wire height at a support is a design
quantity that the registration (steady) arm is adjusted to hold, so the arm takes the static vertical
force this needs (``supports.steady_arm_holds_height``). With that switch off, the arm carries no
static load, and the wire height at the registration point follows from equilibrium: a level wire
then sags there by a few millimetres between the first droppers of two spans, and with presag the
wire's kink between the end droppers loads those droppers instead of the arm. The shape is found
wire by wire, in the linear (small-slope) model that the dynamics uses, with vertical displacements
measured from straight reference lines through the supports:

1. contact wire alone, pinned at the line ends, its height prescribed at the droppers (and the
   registration points): the reactions there are the static dropper (and steady-arm) forces;
2. messenger alone, pinned at the ends and held at the supports, loaded by its weight, the clamps,
   the droppers' weight and the dropper forces: the reactions are the support forces;
3. dropper length = encumbrance + messenger offset − contact-wire offset.

On a stitched line step 2 solves the messenger and the stitch wires together: each stitch wire is
a tensioned beam clamped to the messenger at its two ends (its vertical displacement there is the
messenger's), loaded by its weight and by the droppers that hang from it, with its offsets measured
from the messenger's reference line; its clamps load the messenger.

Dropper weight depends on dropper length, so steps 1–3 repeat until the lengths settle (a few
passes). The dynamic model is then written about this equilibrium: displacement zero is the static
state and the dynamic run starts from it without transient.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from models.catenary.assembly import STITCH, assemble_matrix, assemble_vector
from models.catenary.elements import beam_bending_stiffness, beam_geometric_stiffness, beam_uniform_load
from models.catenary.geometry import Stations
from models.catenary.params import CatenaryParams, WireParams
from models.params import ParameterError


class ShapeError(RuntimeError):
    """The static shape finding did not converge."""


@dataclass(frozen=True)
class StaticShape:
    """Static equilibrium found by :func:`find_shape` (forces in N, lengths and offsets in m).

    contact_offset / messenger_offset, contact_slope / messenger_slope: static vertical offsets from
    the reference lines and slopes at every station, shape (ns,); dropper_length, dropper_force
    (tension, taken at the contact wire end): shape (nd,); steady_arm_force, support_force: upward
    static force of each interior steady arm on the contact wire and of each interior support on the
    messenger, shape (n_spans - 1,); end_reaction_contact / end_reaction_messenger: upward reactions
    at the two pinned line ends, shape (2,); carried_weight: total weight of the catenary, N;
    stitch_offset / stitch_slope: the stitch wires' offsets from the messenger's reference line and
    slopes at every station (NaN where no stitch wire runs), shape (ns,).
    """

    contact_offset: np.ndarray
    contact_slope: np.ndarray
    messenger_offset: np.ndarray
    messenger_slope: np.ndarray
    dropper_length: np.ndarray
    dropper_force: np.ndarray
    steady_arm_force: np.ndarray
    support_force: np.ndarray
    end_reaction_contact: np.ndarray
    end_reaction_messenger: np.ndarray
    carried_weight: float
    stitch_offset: np.ndarray
    stitch_slope: np.ndarray


def _wire_system(stations: Stations, wire: WireParams, gravity: float, n: int | None = None
                 ) -> tuple[sp.csr_matrix, np.ndarray]:
    """Bending + tension stiffness and self-weight load of one wire on DOFs [w0, θ0, w1, θ1, ...],
    in a system of n DOFs (default: the wire's own 2·stations)."""
    s = np.arange(stations.n - 1)
    dofs = np.stack([2 * s, 2 * s + 1, 2 * s + 2, 2 * s + 3], axis=1)
    return _beam_system(stations.element_lengths, dofs, wire, gravity, n or 2 * stations.n)


def _beam_system(length: np.ndarray, dofs: np.ndarray, wire: WireParams, gravity: float, n: int
                 ) -> tuple[sp.csr_matrix, np.ndarray]:
    """Bending + tension stiffness and self-weight load of beam elements of ``length`` on ``dofs``
    (ne, 4), in a system of n DOFs."""
    k = beam_bending_stiffness(length, wire.EI) + beam_geometric_stiffness(length, wire.tension)
    load = assemble_vector(dofs, beam_uniform_load(length, -wire.mass_per_length * gravity), n)
    return assemble_matrix(dofs, k, n), load


@dataclass(frozen=True)
class _HangingWires:
    """The messenger (DOFs [w0, θ0, w1, θ1, ...] at every station) and the stitch wires (their DOFs
    appended) as one static system: stiffness, self-weight load, and the vertical DOF of the
    stitch wire at every station (-1 where none runs; the messenger's at its clamps)."""

    stiffness: sp.csr_matrix
    load: np.ndarray
    stitch_w: np.ndarray
    stitch_t: np.ndarray


def _hanging_wires(params: CatenaryParams, stations: Stations) -> _HangingWires:
    g, ns = params.gravity, stations.n
    stitch_w = np.full(ns, -1, dtype=np.int64)
    stitch_t = np.full(ns, -1, dtype=np.int64)
    n = 2 * ns
    for a, b in stations.stitch_ends:
        inner = np.arange(a + 1, b)
        stitch_w[[a, b]] = 2 * np.array([a, b])
        stitch_w[inner] = n + np.arange(inner.size)
        n += inner.size
        stitch_t[a:b + 1] = n + np.arange(b + 1 - a)
        n += b + 1 - a
    k, load = _wire_system(stations, params.messenger_wire, g, n)
    if params.stitch_wire is not None:
        s = np.arange(ns - 1)
        e = s[(stitch_t[s] >= 0) & (stitch_t[s + 1] >= 0)]
        dofs = np.stack([stitch_w[e], stitch_t[e], stitch_w[e + 1], stitch_t[e + 1]], axis=1)
        k_s, load_s = _beam_system(stations.element_lengths[e], dofs, params.stitch_wire.wire, g, n)
        k, load = k + k_s, load + load_s
        load[2 * stations.stitch_ends.ravel()] -= params.stitch_wire.clamp_mass * g
    return _HangingWires(stiffness=k.tocsr(), load=load, stitch_w=stitch_w, stitch_t=stitch_t)


def _kink_forces(supports_x: np.ndarray, heights: np.ndarray, tension: float) -> tuple[np.ndarray, np.ndarray]:
    """The upward forces that hold a wire of ``tension`` where its straight reference line through
    ``heights`` at the supports kinks: at each interior support, and at the two line ends."""
    slope = np.diff(heights) / np.diff(supports_x)
    return tension * (slope[:-1] - slope[1:]), tension * np.array([-slope[0], slope[-1]])


def _solve_prescribed(k: sp.csr_matrix, load: np.ndarray, fixed: np.ndarray, values: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Solve K q = load with q[fixed] = values; returns (q, upward reactions at the fixed DOFs)."""
    n = k.shape[0]
    free = np.setdiff1d(np.arange(n), fixed)
    q = np.zeros(n)
    q[fixed] = values
    rhs = load[free] - k[free][:, fixed] @ values
    q[free] = spsolve(k[free][:, free].tocsc(), rhs)
    reactions = (k @ q - load)[fixed]
    return q, reactions


def find_shape(params: CatenaryParams, stations: Stations, max_passes: int = 20,
               tolerance: float = 1e-10) -> StaticShape:
    """Find the static shape (see the module docstring)."""
    g = params.gravity
    drop = params.droppers
    line = params.line
    k_c, load_c0 = _wire_system(stations, params.contact_wire, g)
    hanging = _hanging_wires(params, stations)
    k_m, load_m0 = hanging.stiffness, hanging.load
    d_st = stations.dropper
    interior = stations.support[1:-1]
    ends = stations.support[[0, -1]]

    load_c0 = load_c0.copy()
    load_c0[2 * d_st] -= drop.clamp_mass_contact * g
    arm_mass = params.supports.per_support(stations.support.size)[2][1:-1]
    load_c0[2 * interior] -= arm_mass * g
    held = interior if params.supports.steady_arm_holds_height else interior[:0]
    # the contact wire's kinks at the supports where its design height changes: held by the steady
    # arms, or loading the wire there where they hold no static load
    supports_x = stations.x[stations.support]
    contact_kink, contact_kink_end = _kink_forces(supports_x, line.support_heights(), params.contact_wire.tension)
    if not held.size and line.contact_wire_heights:
        load_c0[2 * interior] -= contact_kink
    fixed_c = np.concatenate([2 * ends, 2 * d_st, 2 * held])
    values_c = np.concatenate([stations.design_offset[ends], stations.design_offset[d_st],
                               stations.design_offset[held]])
    fixed_m = np.concatenate([2 * ends, 2 * interior])
    # the vertical DOF of the wire each dropper hangs from
    hang = np.where(stations.dropper_wire == STITCH, hanging.stitch_w[d_st], 2 * d_st)

    # the encumbrance at each dropper: linear between its span's supports (the messenger's straight
    # reference line through its supports)
    enc_support = line.support_encumbrances()
    encumbrance = line.encumbrance if not line.encumbrances else np.interp(stations.x[d_st], supports_x, enc_support)
    length = np.full(d_st.size, 1.0) * encumbrance
    for _ in range(max_passes):
        half_weight = 0.5 * drop.mass_per_length * length * g
        load_c = load_c0.copy()
        load_c[2 * d_st] -= half_weight
        q_c, r_c = _solve_prescribed(k_c, load_c, fixed_c, values_c)
        n_end, n_d = 2, d_st.size
        dropper_force = r_c[n_end:n_end + n_d]
        load_m = load_m0.copy()
        np.subtract.at(load_m, hang, dropper_force + half_weight + drop.clamp_mass_messenger * g)
        q_m, r_m = _solve_prescribed(k_m, load_m, fixed_m, np.zeros(fixed_m.size))
        new_length = encumbrance + q_m[hang] - q_c[2 * d_st]
        converged = np.max(np.abs(new_length - length)) < tolerance
        length = new_length
        if converged:
            break
    else:  # pragma: no cover - the dropper weight is a small correction; this does not happen
        raise ShapeError("static shape finding did not converge")
    if np.any(length <= 0):
        name = "catenary.line.encumbrances" if line.encumbrances else "catenary.line.encumbrance"
        raise ParameterError(name, list(line.encumbrances) if line.encumbrances else line.encumbrance,
                             f"too small: the messenger sags below the contact wire (shortest dropper "
                             f"{length.min():.3f} m)")
    support_force, end_reaction_messenger = r_m[2:], r_m[:2]
    steady_arm_force = r_c[n_end + n_d:] if held.size else np.zeros(interior.size)
    end_reaction_contact = r_c[:2]
    if line.encumbrances or line.contact_wire_heights:
        # where the design height or the encumbrance changes, a wire's reference line kinks at the
        # support: its tension's vertical component there is carried by the support (the steady
        # arm for the contact wire, the messenger support) and at the line's ends
        tension = params.messenger_wire.tension
        kink, end = _kink_forces(supports_x, line.support_heights() + enc_support, tension)
        support_force, end_reaction_messenger = support_force + kink, end_reaction_messenger + end
        end_reaction_contact = end_reaction_contact + contact_kink_end
        if held.size:
            steady_arm_force = steady_arm_force + contact_kink

    weight = (params.contact_wire.mass_per_length + params.messenger_wire.mass_per_length) * line.length * g
    weight += d_st.size * (drop.clamp_mass_contact + drop.clamp_mass_messenger) * g
    weight += drop.mass_per_length * length.sum() * g + arm_mass.sum() * g
    stitch = params.stitch_wire
    if stitch is not None:
        x = stations.x
        ends_x = x[stations.stitch_ends]
        weight += (stitch.mass_per_length * float((ends_x[:, 1] - ends_x[:, 0]).sum())
                   + stitch.clamp_mass * stations.stitch_ends.size) * g
    runs = hanging.stitch_w >= 0
    stitch_offset = np.where(runs, q_m[np.maximum(hanging.stitch_w, 0)], np.nan)
    stitch_slope = np.where(runs, q_m[np.maximum(hanging.stitch_t, 0)], np.nan)
    return StaticShape(
        contact_offset=q_c[0::2], contact_slope=q_c[1::2],
        messenger_offset=q_m[0:2 * stations.n:2], messenger_slope=q_m[1:2 * stations.n:2],
        dropper_length=length, dropper_force=dropper_force,
        steady_arm_force=steady_arm_force, support_force=support_force,
        end_reaction_contact=end_reaction_contact, end_reaction_messenger=end_reaction_messenger,
        carried_weight=float(weight), stitch_offset=stitch_offset, stitch_slope=stitch_slope)
