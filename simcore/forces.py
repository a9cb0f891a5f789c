"""Force passes: per particle, then per pair, with no atomics and no race.

``own_forces_range`` sets each active particle's gravity m g (free spheres only: a clump's
acts on its body), its external force and torque, air drag (simcore.air.air_drag; code 0:
no air; free spheres only) and wall contacts (the deepest contact per wall, only for walls
in reach); then the pair loop computes each pair of a half Verlet list once and adds
the force to both spheres, slab-coloured so that no two threads write one particle (see
below). Clumps and spheres share this one path. The pair loop is written once and
compiled in five variants (open or periodic, dry or cohesive, and the open, dry one also
without rolling friction: ``pair_kind``), the own pass in two (dry or cohesive), so that
the common open, dry bed runs none of the other cases' code per contact.

Geometry of a pair contact: n = (x_i - x_j)/d, overlap = r_i + r_j - d, contact arms
a_i = r_i - overlap/2 and a_j = r_j - overlap/2, R* = r_i r_j/(r_i + r_j),
m* = m_i m_j/(m_i + m_j); velocity of i's surface relative to j's at the contact:
v_i - v_j - (a_i w_i + a_j w_j) x n. On a wall: R* = r_i, m* = m_i, a_i = r_i - overlap,
and the wall's own velocity at the contact point is subtracted.
"""

from __future__ import annotations

import math

from simcore._numba import inline_kernel, prange, specialise, twins
from simcore.air import air_drag
from simcore.contact import law_force, may_cohere, may_roll, pull_off_distance, rolling_pair, rolling_torque
from simcore.neighbors import is_periodic, minimum_image
from simcore.wall_kernels import contact_of_wall, wall_count, wall_material

# ----------------------------------------------------------------------------- half lists
# The production path of Simulation: every pair is computed once (its owner's half row, see
# simcore.neighbors.build_half) and its force added to both spheres. Races are excluded by
# colouring: x-slabs of even index are done in parallel first, then odd ones; a pair spans
# at most two neighbouring slabs and is done by the lower one, so no two threads ever write
# one particle. The order in which a particle receives its contributions is fixed by the
# slab lists, not by the threads: a run is bitwise the same on any number of threads, and
# F_ji = -F_ij to the last bit (momentum is conserved exactly).
#
# Arguments come in groups (tuples): particles (ParticleState.kernel_args()), walls
# (WallSet.kernel_args(), read only through simcore.wall_kernels' entry functions), air
# (an air field's kernel_args()), neighbours (see simcore.simulation) and the contact law
# (pair table of simcore.contact, reach: the law's largest pull-off distance, m).

# Compile-time flags of the force loops (simcore._numba.specialise): each loop is compiled
# once per combination, so an open, dry bed runs no minimum-image code and no cohesion
# branch per contact. The values here are those of the general variants.
PERIODIC = True   # some axis is periodic: minimum-image separations
COHESIVE = True   # the table has a cohesive law: pull-off cut and the cohesive branches
ROLLING = True    # some pair has rolling friction (the pair pass's rolling torque)


@inline_kernel
def _sphere_of(i, pos, vel, omega, radius, mass, material):
    """Position (m), velocity (m/s), spin (rad/s), radius (m), mass (kg) and material of
    particle i as scalars."""
    return (pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], vel[i, 1], vel[i, 2], omega[i, 0], omega[i, 1],
            omega[i, 2], radius[i], mass[i], material[i])


def _own_forces(lo, hi, t, dt, particles, walls, air, wall_hist, wall_near, law, gravity):
    """Gravity, the external force, air drag and wall contacts of the active particles
    lo..hi-1: sets (not adds) force, torque and contact_sum; the pair pass adds to them
    afterwards. (A range, not one particle, per call: a call passing thirty arrays costs
    more than a particle.)"""
    (active, pos, vel, omega, force, torque, radius, mass, inv_mass, inertia, inv_inertia, material, drag_factor,
     contact_sum, ext_force, ext_torque, body) = particles
    air_code, air_params, grid_meta, grid_uvw = air
    pair, reach = law
    nw = wall_count(walls)
    for i in range(lo, hi):
        if not active[i]:
            continue
        xi, yi, zi, vxi, vyi, vzi, wxi, wyi, wzi, ri, mi, mat_i = _sphere_of(i, pos, vel, omega, radius, mass,
                                                                            material)
        tx = ext_torque[i, 0]
        ty = ext_torque[i, 1]
        tz = ext_torque[i, 2]
        csum = 0.0
        free = body[i] < 0  # gravity and air of a clump act once, on its body (simcore.clump_kernels)
        if free:
            fx = mi * gravity[0] + ext_force[i, 0]
            fy = mi * gravity[1] + ext_force[i, 1]
            fz = mi * gravity[2] + ext_force[i, 2]
        else:
            fx = ext_force[i, 0]
            fy = ext_force[i, 1]
            fz = ext_force[i, 2]
        if air_code != 0 and free:
            ax, ay, az = air_drag(air_code, air_params, grid_meta, grid_uvw, xi, yi, zi, vxi, vyi, vzi, ri,
                                  drag_factor[i], t)
            fx += ax
            fy += ay
            fz += az
        for w in range(nw):
            if not wall_near[i, w]:
                continue  # out of reach until the next build; its history was zeroed when it left
            mat_w = wall_material(walls, w)
            # a cohesive law acts out to its pull-off distance: ask the wall for a sphere that
            # much larger, then take the distance off again
            gap = pull_off_distance(pair, mat_i, mat_w, ri) if COHESIVE and reach > 0.0 else 0.0
            ov, nx, ny, nz, cpx, cpy, cpz, wvx, wvy, wvz = contact_of_wall(walls, w, t, xi, yi, zi, ri + gap)
            if ov <= 0.0:
                wall_hist[i, w, 0] = 0.0
                wall_hist[i, w, 1] = 0.0
                wall_hist[i, w, 2] = 0.0
                continue
            ov -= gap
            ai = ri - ov
            sx = ai * wxi
            sy = ai * wyi
            sz = ai * wzi
            vx = vxi - (sy * nz - sz * ny) - wvx
            vy = vyi - (sz * nx - sx * nz) - wvy
            vz = vzi - (sx * ny - sy * nx) - wvz
            fn, ftx, fty, ftz, h0, h1, h2 = law_force(
                COHESIVE, pair, mat_i, mat_w, ov, ri, mi, nx, ny, nz, vx, vy, vz,
                wall_hist[i, w, 0], wall_hist[i, w, 1], wall_hist[i, w, 2], dt)
            wall_hist[i, w, 0] = h0
            wall_hist[i, w, 1] = h1
            wall_hist[i, w, 2] = h2
            fx += fn * nx + ftx
            fy += fn * ny + fty
            fz += fn * nz + ftz
            csum += abs(fn)
            tx += -ai * (ny * ftz - nz * fty)
            ty += -ai * (nz * ftx - nx * ftz)
            tz += -ai * (nx * fty - ny * ftx)
            rx, ry, rz = rolling_torque(pair, mat_i, mat_w, fn, ai, wxi, wyi, wzi, inertia[i], dt)
            tx += rx
            ty += ry
            tz += rz
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        torque[i, 0] = tx
        torque[i, 1] = ty
        torque[i, 2] = tz
        contact_sum[i] = csum


def _pair_forces(qlo, qhi, order, dt, particles, neigh, nneigh, hist, law, box):
    """Every pair in the half rows of particles order[qlo..qhi-1]: the force on i is added
    to i, its opposite to j. ``box``: the periodic axes (simcore.neighbors.build_half);
    a pair across a seam is taken at its minimum-image separation."""
    (active, pos, vel, omega, force, torque, radius, mass, inv_mass, inertia, inv_inertia, material, drag_factor,
     contact_sum, ext_force, ext_torque, body) = particles
    pair, reach = law
    for q in range(qlo, qhi):
        i = order[q]
        if not active[i]:
            continue
        xi, yi, zi, vxi, vyi, vzi, wxi, wyi, wzi, ri, mi, mat_i = _sphere_of(i, pos, vel, omega, radius, mass,
                                                                            material)
        fx = fy = fz = tx = ty = tz = csum = 0.0
        for k in range(nneigh[i]):
            j = neigh[i, k]
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            dz = zi - pos[j, 2]
            if PERIODIC:
                dx, dy, dz = minimum_image(dx, dy, dz, box)
            d2 = dx * dx + dy * dy + dz * dz
            rj = radius[j]
            rs = ri + rj
            cut = rs
            if COHESIVE and reach > 0.0:  # the surfaces let go at the law's pull-off distance
                cut += pull_off_distance(pair, mat_i, material[j], ri * rj / rs)
            if d2 >= cut * cut or d2 == 0.0 or not active[j]:
                hist[i, k, 0] = 0.0
                hist[i, k, 1] = 0.0
                hist[i, k, 2] = 0.0
                continue
            d = math.sqrt(d2)
            inv_d = 1.0 / d
            nx = dx * inv_d
            ny = dy * inv_d
            nz = dz * inv_d
            ov = rs - d
            ai = ri - 0.5 * ov
            aj = rj - 0.5 * ov
            mj = mass[j]
            wxj = omega[j, 0]
            wyj = omega[j, 1]
            wzj = omega[j, 2]
            sx = ai * wxi + aj * wxj
            sy = ai * wyi + aj * wyj
            sz = ai * wzi + aj * wzj
            vx = (vxi - vel[j, 0]) - (sy * nz - sz * ny)
            vy = (vyi - vel[j, 1]) - (sz * nx - sx * nz)
            vz = (vzi - vel[j, 2]) - (sx * ny - sy * nx)
            mat_j = material[j]
            fn, ftx, fty, ftz, h0, h1, h2 = law_force(
                COHESIVE, pair, mat_i, mat_j, ov, ri * rj / rs, mi * mj / (mi + mj), nx, ny, nz, vx, vy, vz,
                hist[i, k, 0], hist[i, k, 1], hist[i, k, 2], dt)
            hist[i, k, 0] = h0
            hist[i, k, 1] = h1
            hist[i, k, 2] = h2
            cx = fn * nx + ftx
            cy = fn * ny + fty
            cz = fn * nz + ftz
            fx += cx
            fy += cy
            fz += cz
            force[j, 0] -= cx
            force[j, 1] -= cy
            force[j, 2] -= cz
            afn = abs(fn)
            csum += afn
            contact_sum[j] += afn
            # -(n x F_t): the tangential torque per unit arm, the same on both spheres
            ux = -(ny * ftz - nz * fty)
            uy = -(nz * ftx - nx * ftz)
            uz = -(nx * fty - ny * ftx)
            if ROLLING:
                rx, ry, rz, qx, qy, qz = rolling_pair(pair, mat_i, mat_j, fn, ai, aj, wxi - wxj, wyi - wyj,
                                                      wzi - wzj, inertia[i], inertia[j], dt)
            else:
                # a compile-time zero: the variant's additions fold away
                rx = ry = rz = qx = qy = qz = 0.0
            tx += ai * ux + rx
            ty += ai * uy + ry
            tz += ai * uz + rz
            torque[j, 0] += aj * ux + qx
            torque[j, 1] += aj * uy + qy
            torque[j, 2] += aj * uz + qz
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        torque[i, 0] += tx
        torque[i, 1] += ty
        torque[i, 2] += tz
        contact_sum[i] += csum


own_forces_dry = specialise(_own_forces, "_dry", COHESIVE=False)
own_forces_range = specialise(_own_forces, "_general", COHESIVE=True)
pair_forces_open = specialise(_pair_forces, "_open", PERIODIC=False, COHESIVE=False)
# the headline bed: open, dry and no rolling friction (a table-wide zero mu_r); the rolling
# call's test and arguments cost 3-5 % of the pair pass there (measured, 20 k bench bed)
pair_forces_plain = specialise(_pair_forces, "_plain", PERIODIC=False, COHESIVE=False, ROLLING=False)
pair_forces_periodic = specialise(_pair_forces, "_periodic", PERIODIC=True, COHESIVE=False)
pair_forces_cohesive = specialise(_pair_forces, "_cohesive", PERIODIC=False, COHESIVE=True)
pair_forces_range = specialise(_pair_forces, "_general", PERIODIC=True, COHESIVE=True)


@inline_kernel
def pair_kind(law, box):
    """Which pair-loop variant fits: 0 open and dry, 1 periodic, 2 cohesive, 3 both; 4 open
    and dry with no rolling friction in the table."""
    kind = (1 if is_periodic(box) else 0) + (2 if may_cohere(law[0]) else 0)
    return 4 if kind == 0 and not may_roll(law[0]) else kind


@inline_kernel
def _pairs_of_slab(kind, qlo, qhi, order, dt, particles, neigh, nneigh, hist, law, box):
    if kind == 4:
        pair_forces_plain(qlo, qhi, order, dt, particles, neigh, nneigh, hist, law, box)
    elif kind == 0:
        pair_forces_open(qlo, qhi, order, dt, particles, neigh, nneigh, hist, law, box)
    elif kind == 1:
        pair_forces_periodic(qlo, qhi, order, dt, particles, neigh, nneigh, hist, law, box)
    elif kind == 2:
        pair_forces_cohesive(qlo, qhi, order, dt, particles, neigh, nneigh, hist, law, box)
    else:
        pair_forces_range(qlo, qhi, order, dt, particles, neigh, nneigh, hist, law, box)


def _forces_half(n, t, dt, particles, walls, air, neighbours, law, gravity):
    """All forces and torques of one step (time t, s): own forces per particle, then
    the pairs of the half lists, slab-coloured."""
    neigh, nneigh, hist, slab_start, slab_order, pos_build, wall_hist, wall_near, box = neighbours
    chunk = 256
    kind = pair_kind(law, box)
    for c in prange((n + chunk - 1) // chunk):
        if kind == 2 or kind == 3:
            own_forces_range(c * chunk, min(n, (c + 1) * chunk), t, dt, particles, walls, air, wall_hist,
                             wall_near, law, gravity)
        else:
            own_forces_dry(c * chunk, min(n, (c + 1) * chunk), t, dt, particles, walls, air, wall_hist, wall_near,
                           law, gravity)
    nslab = slab_start.shape[0] - 1
    for parity in range(2):
        for h in prange((nslab - parity + 1) // 2):
            s = parity + 2 * h
            _pairs_of_slab(kind, slab_start[s], slab_start[s + 1], slab_order, dt, particles, neigh, nneigh, hist,
                           law, box)


forces_half_serial, forces_half_parallel = twins(_forces_half)
