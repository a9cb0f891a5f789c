"""Numba kernels of the staggered (MAC) projection solver, over flat arrays.

Every array has the padded shape of the domain flattened (C order); ``s0, s1, s2`` are
the strides of the three axes in that flat index. A velocity component ``a`` lives on
the +a faces of the cells: ``q[m]`` is the face between cell m and cell m + s_a.
The discretisation is the one of Griebel, Dornseifer and Neunhoeffer (Numerical
Simulation in Fluid Dynamics, SIAM 1998, ch. 3), written once for any component:
conservative advection as a blend of central differences and donor cell (weight gamma:
the fixed UPWIND in a steady solve, whose step keeps the Courant number below it, which
makes the explicit step stable), viscous stress as
div(nu grad q) with a cell-varying viscosity (laminar + eddy).

The loops over faces and cells are written once with ``prange`` and compiled serial and
parallel (simcore._numba.twins, as the DEM's per-particle loops). Every iteration
writes only its own face or cell and reads the arrays of the previous stage, so the
parallel kernels give bitwise the serial result on any number of threads; the solver
takes them when Numba has more than one thread and the grid is large enough
(``PARALLEL_MIN_CELLS``) for the threads to pay their start-up.
"""

from __future__ import annotations

import math
import types

import numba

from simcore._numba import FASTMATH, KERNEL, PARALLEL, kernel, prange, twins

#: the donor-cell (upwind) weight gamma of the advection blend (Griebel et al. 1998): a
#: fixed share, so that a steady field does not depend on the pseudo-time step; a step
#: keeps its Courant number below gamma / COURANT_MARGIN (their stability condition,
#: gamma >= max |u| dt / h). Chosen on the winnower chamber against OpenFOAM
#: (docs/simcore_fluid.md, Advection blend).
UPWIND = 0.25
#: a step's Courant number stays below gamma / COURANT_MARGIN: the field may speed up
#: between two step choices (every ``check_every`` steps)
COURANT_MARGIN = 1.1
#: fewest fluid cells for which a step uses the parallel kernels
PARALLEL_MIN_CELLS = 4096


def _twins_exact_division(fn):
    """simcore._numba.twins with fastmath's arcp (division as multiplication by the
    reciprocal) left out, for a loop whose divisor is loop-invariant."""
    fm = set(FASTMATH) - {"arcp"} if FASTMATH else False
    opts = ({**KERNEL, "fastmath": fm}, {**PARALLEL, "fastmath": fm})
    out = []
    for suffix, o in zip(("_serial", "_parallel"), opts):
        f = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + suffix, fn.__defaults__, fn.__closure__)
        f.__qualname__ = fn.__qualname__ + suffix
        f.__module__ = fn.__module__
        out.append(numba.njit(**o)(f))
    return tuple(out)


def _predictor(idx, a, q, ua, ub, uc, b_axis, c_axis, nu, h, s, dt, gam, body, src, damp, out):
    """Tentative velocity F = q + dt (diffusion - advection + body + src), implicit in the
    face damping ``damp`` (1/s: porous plates, drag of the particles): F /= 1 + dt damp.

    ``q`` the component on its faces (direction a); ``ua`` the same array (transport
    velocity along a), ``ub`` and ``uc`` the components along the two other axes
    ``b_axis`` and ``c_axis``. ``h`` and ``s`` the cell sizes and strides per axis.
    """
    sa = s[a]
    ha = h[a]
    for n in prange(idx.shape[0]):
        m = idx[n]
        qm = q[m]
        # along a: transport by q itself
        vp = 0.5 * (qm + q[m + sa])
        vm = 0.5 * (q[m - sa] + qm)
        adv = (vp * vp - vm * vm + gam * (abs(vp) * 0.5 * (qm - q[m + sa]) - abs(vm) * 0.5 * (q[m - sa] - qm))) / ha
        dif = (nu[m + sa] * (q[m + sa] - qm) - nu[m] * (qm - q[m - sa])) / (ha * ha)
        for t in range(2):
            if t == 0:
                vb = ub
                bx = b_axis
            else:
                vb = uc
                bx = c_axis
            sb = s[bx]
            hb = h[bx]
            vp = 0.5 * (vb[m] + vb[m + sa])
            vm = 0.5 * (vb[m - sb] + vb[m - sb + sa])
            qp = q[m + sb]
            qn = q[m - sb]
            adv += (vp * 0.5 * (qm + qp) - vm * 0.5 * (qn + qm)
                    + gam * (abs(vp) * 0.5 * (qm - qp) - abs(vm) * 0.5 * (qn - qm))) / hb
            nup = 0.25 * (nu[m] + nu[m + sa] + nu[m + sb] + nu[m + sa + sb])
            num = 0.25 * (nu[m - sb] + nu[m + sa - sb] + nu[m] + nu[m + sa])
            dif += (nup * (qp - qm) - num * (qm - qn)) / (hb * hb)
        out[m] = (qm + dt * (dif - adv + body + src[m])) / (1.0 + dt * damp[m])


predictor_serial, predictor_parallel = twins(_predictor)


def _divergence(cells, fu, fv, fw, eu, ev, ew, h, s, out):
    """div(eps F) per fluid cell (1/s), eps the face void fraction (1 without particles)."""
    for n in prange(cells.shape[0]):
        m = cells[n]
        out[n] = ((eu[m] * fu[m] - eu[m - s[0]] * fu[m - s[0]]) / h[0]
                  + (ev[m] * fv[m] - ev[m - s[1]] * fv[m - s[1]]) / h[1]
                  + (ew[m] * fw[m] - ew[m - s[2]] * fw[m - s[2]]) / h[2])


# without fastmath's arcp: the parallel loop hoists h[a] out of the loop and, with arcp,
# divides by multiplying with 1/h, which the serial loop (where h[a] is reloaded) does not,
# so the two differed in the last bit; with exact divisions both are the serial kernel of before
divergence_serial, divergence_parallel = _twins_exact_division(_divergence)


def _correct(idx, a, f, p, eps, damp, h, s, dt, q):
    """q = F - dt / (eps (1 + dt damp)) grad p on the unknown faces (p kinematic, m^2/s^2):
    the pressure acts through the same implicit damping as the momentum, so that a
    steady state does not depend on dt."""
    sa = s[a]
    ha = h[a]
    for n in prange(idx.shape[0]):
        m = idx[n]
        q[m] = f[m] - dt / (eps[m] * (1.0 + dt * damp[m])) * (p[m + sa] - p[m]) / ha


correct_serial, correct_parallel = twins(_correct)


def _scatter(cells, values, out):
    for n in prange(cells.shape[0]):
        out[cells[n]] = values[n]


def _copy(src, out):
    for m in prange(src.shape[0]):
        out[m] = src[m]


scatter_serial, scatter_parallel = twins(_scatter)
copy_serial, copy_parallel = twins(_copy)
#: (serial, parallel) by name, for the solver's choice per step
TWINS = {"predictor": (predictor_serial, predictor_parallel), "divergence": (divergence_serial, divergence_parallel),
         "correct": (correct_serial, correct_parallel), "scatter": (scatter_serial, scatter_parallel),
         "copy": (copy_serial, copy_parallel)}


@kernel
def fill_ghosts(q, fixed_slot, fixed_val, g_slot, g_start, g_nb, g_coef, g_const):
    """Boundary values: fixed normal faces, then ghost slots as the mean over their
    unknown neighbours of coef * q[nb] + const (no-slip reflection: coef = -1, const =
    2 u_wall; zero gradient: coef = 1, const = 0)."""
    for n in range(fixed_slot.shape[0]):
        q[fixed_slot[n]] = fixed_val[n]
    for n in range(g_slot.shape[0]):
        lo = g_start[n]
        hi = g_start[n + 1]
        acc = 0.0
        for e in range(lo, hi):
            acc += g_coef[e] * q[g_nb[e]] + g_const[e]
        q[g_slot[n]] = acc / (hi - lo)


@kernel
def max_abs(idx, q):
    v = 0.0
    for n in range(idx.shape[0]):
        x = abs(q[idx[n]])
        if x > v or x != x:
            v = x
            if x != x:
                return math.inf
    return v


@kernel
def max_abs_all(q):
    """max |q| over a whole array (NaN propagates like numpy's max)."""
    v = 0.0
    for m in range(q.shape[0]):
        x = abs(q[m])
        if x != x:
            return x
        if x > v:
            v = x
    return v


@kernel
def max_change(idx, q, q_old, per):
    """(largest |q - q_old| / per over the faces, the face where it is; inf and the face on
    NaN). ``per``: each face's pseudo-time step for a rate (the local steps), or ones for
    the change itself (the march; dividing by 1.0 is exact)."""
    v = 0.0
    where = -1
    for n in range(idx.shape[0]):
        m = idx[n]
        d = abs(q[m] - q_old[m]) / per[m]
        if d != d:
            return math.inf, m
        if d > v:
            v = d
            where = m
    return v, where
