"""The step, written once for every effect; ``dem.core.kernels.compiled`` makes one copy of this
module per set of effects with the switches below frozen, so the code of a switched-off
effect is compiled away (no neighbour grid without particle–particle contacts, no history
without friction, no orientation without clumps), and numba caches each copy's machine code
on disk. Imports are absolute, so that a copy outside the package imports the same kernels.

One step (velocity Verlet) is a sequence of stages, each a function of its own: ``move``
(first half kick, drift, rotation, removal), ``place_spheres``, ``release`` (the feed),
``neighbour_list``, ``clear_forces``, ``pair_forces``, ``wall_forces``, ``mesh_forces`` and
``final_kick``. The normal damping of each contact is implicit in the end-of-step normal
velocity, which keeps the restitution of short, strongly damped contacts accurate. Every
loop visits the active bodies and spheres in ascending order (``active_lists``), so that
forces are summed in one fixed order and a run is deterministic.

A helper inlined into a loop reads the arrays it is given before its first branch and writes
them after its last (``kick``, ``pair_contact``), or takes scalars (``dem.core.kernels.rigid``):
numba counts a reference to each array argument of an inlined call, and where an array is
touched inside a branch those counts stay in the loop as atomic operations at every call (on
a dense bed they took about a third of the serial step's time).
"""
import math

import numpy as np
from numba import prange

from dem.core.kernels.contact import hertz_mindlin
from dem.core.kernels.jit import inline, kernel, parallel_kernel
from dem.core.kernels.mesh import DISCHARGE, MAX_WIRE_CONTACTS, WIRE_R, classify, wire_contacts
from dem.core.kernels.neighbours import build_pairs, min_image
from dem.core.kernels.records import (ACTIVE, FEED_BLOCKED, FEED_NEXT, FEED_RETRY, LOST, MOTION_OMEGA,
                                 MOTION_X, MOTION_Y, MOTION_Z, NAN, OK, OVERFLOW, OVERLAP, PAIR_COUNT,
                                 REBUILD, REBUILDS, REMOVED)
from dem.core.kernels.rigid import inverse_inertia_apply, midpoint_rotation, turn

#: the effect switches (dem.core.scene.Effects): frozen constants of each generated copy
PAIRS = True
WALLS = True
FRICTION = True
ROLLING = True
CLUMPS = True
MOVING = True
PERIODIC = True
CLOSED = True
FEED = True
MESH = True
#: forces summed per body from per-contact slots (threads > 1) instead of added in place; the
#: same sums in the same order either way
PARALLEL = True
#: each switch and the dem.core.scene.Effects field it is set from
SWITCHES = {"PAIRS": "pairs", "WALLS": "walls", "FRICTION": "friction", "ROLLING": "rolling",
            "CLUMPS": "clumps", "MOVING": "moving_walls", "PERIODIC": "periodic", "CLOSED": "closed",
            "FEED": "feed", "MESH": "mesh"}


@inline
def active_lists(bodies, spheres, abody, asph):
    """Write the active bodies and spheres, ascending, to abody and asph; return their counts."""
    na = 0
    for b in range(bodies.state.shape[0]):
        if bodies.state[b] == ACTIVE:
            abody[na] = b
            na += 1
    nsa = 0
    for s in range(spheres.active.shape[0]):
        if spheres.active[s]:
            asph[nsa] = s
            nsa += 1
    return na, nsa


@inline
def body_of(sbody, s):
    """The body of sphere s: without clumps every body is one sphere, its own index."""
    return sbody[s] if CLUMPS else s


@inline
def kick(b, h, gx, gy, gz, bv, bw, bq, bmass, binertia, bforce, btorque, broll):
    """Half kick (h = dt/2, s) of body b. Rolling friction (capacity ``broll[b]`` = Σ μ_r F_n R,
    N m) opposes the resulting spin and may stop it, never reverse it. The body's numbers are
    read first and written last: no array is touched inside a branch (module docstring)."""
    inv_m = 1.0 / bmass[b]
    vx = bv[b, 0] + h * (bforce[b, 0] * inv_m + gx)
    vy = bv[b, 1] + h * (bforce[b, 1] * inv_m + gy)
    vz = bv[b, 2] + h * (bforce[b, 2] * inv_m + gz)
    tx, ty, tz = btorque[b, 0], btorque[b, 1], btorque[b, 2]
    i0 = binertia[b, 0]
    i1, i2, qw, qx, qy, qz = i0, i0, 1.0, 0.0, 0.0, 0.0
    if CLUMPS:
        i1, i2 = binertia[b, 1], binertia[b, 2]
        qw, qx, qy, qz = bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3]
    roll = broll[b] if ROLLING else 0.0
    w0, w1, w2 = bw[b, 0], bw[b, 1], bw[b, 2]
    if CLUMPS:
        dwx, dwy, dwz = inverse_inertia_apply(qw, qx, qy, qz, i0, i1, i2, h * tx, h * ty, h * tz)
    else:
        k = h / i0
        dwx, dwy, dwz = k * tx, k * ty, k * tz
    wx, wy, wz = w0 + dwx, w1 + dwy, w2 + dwz
    if ROLLING and roll > 0.0:
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        if wn > 0.0:
            m = h * roll / wn          # torque impulse per unit ω, along −ω̂
            if CLUMPS:
                ex, ey, ez = inverse_inertia_apply(qw, qx, qy, qz, i0, i1, i2, -m * wx, -m * wy, -m * wz)
            else:
                k = m / i0
                ex, ey, ez = -k * wx, -k * wy, -k * wz
            dc = (ex * wx + ey * wy + ez * wz) / wn
            if wn + dc <= 0.0:
                wx, wy, wz = 0.0, 0.0, 0.0
            else:
                wx, wy, wz = wx + ex, wy + ey, wz + ez
    bv[b, 0], bv[b, 1], bv[b, 2] = vx, vy, vz
    bw[b, 0], bw[b, 1], bw[b, 2] = wx, wy, wz


@inline
def flat_force(i, nx, ny, nz, delta, arm, uvx, uvy, uvz, mw, h0, h1, h2, dt, bx, bv, bw, bmass, sx,
               sbody, smat, estar, gstar, damp, mu, mur):
    """Sphere i on a flat surface (plane or wire: R* = R_i, m* = body mass) of material mw
    moving at (uvx, uvy, uvz) m/s; unit normal n towards the sphere, ``arm`` = distance (m)
    from the sphere's centre to the contact point. Returns the force (N) and torque (N m) on
    the body, its rolling-torque capacity (N m) and the new tangential spring (m)."""
    bi = body_of(sbody, i)
    mi = smat[i]
    ri_ = arm + delta
    aix, aiy, aiz = -arm * nx, -arm * ny, -arm * nz
    if CLUMPS:
        aix += sx[i, 0] - bx[bi, 0]
        aiy += sx[i, 1] - bx[bi, 1]
        aiz += sx[i, 2] - bx[bi, 2]
    wix, wiy, wiz = bw[bi, 0], bw[bi, 1], bw[bi, 2]
    vx = bv[bi, 0] + wiy * aiz - wiz * aiy - uvx
    vy = bv[bi, 1] + wiz * aix - wix * aiz - uvy
    vz = bv[bi, 2] + wix * aiy - wiy * aix - uvz
    fn, fx, fy, fz, hx, hy, hz = hertz_mindlin(
        delta, nx, ny, nz, vx, vy, vz, ri_, bmass[bi], estar[mi, mw], gstar[mi, mw], damp[mi, mw],
        mu[mi, mw], FRICTION, h0, h1, h2, dt)
    roll = mur[mi, mw] * fn * arm if ROLLING else 0.0    # |T| = μ_r F_n R_i (Eq. 7)
    return fx, fy, fz, aiy * fz - aiz * fy, aiz * fx - aix * fz, aix * fy - aiy * fx, roll, hx, hy, hz


@inline
def flat_contact(i, nx, ny, nz, delta, arm, uvx, uvy, uvz, mw, h0, h1, h2, dt, bodies, spheres,
                 materials):
    """``flat_force`` added to the body of sphere i; returns the new tangential spring (m)."""
    bi = body_of(spheres.body, i)
    fx, fy, fz, tx, ty, tz, roll, hx, hy, hz = flat_force(
        i, nx, ny, nz, delta, arm, uvx, uvy, uvz, mw, h0, h1, h2, dt, bodies.x, bodies.v, bodies.w,
        bodies.mass, spheres.x, spheres.body, spheres.material, materials.estar, materials.gstar,
        materials.damp, materials.mu, materials.mur)
    bodies.force[bi, 0] += fx
    bodies.force[bi, 1] += fy
    bodies.force[bi, 2] += fz
    bodies.torque[bi, 0] += tx
    bodies.torque[bi, 1] += ty
    bodies.torque[bi, 2] += tz
    if ROLLING:
        bodies.roll[bi] += roll
    return hx, hy, hz


@inline
def screen_motion(mesh, t):
    """Displacement (m) and velocity (m/s) of the screen at time t (s): six numbers."""
    om = mesh.motion[MOTION_OMEGA]
    sn = math.sin(om * t)
    cs = om * math.cos(om * t)
    ax, ay, az = mesh.motion[MOTION_X], mesh.motion[MOTION_Y], mesh.motion[MOTION_Z]
    return ax * sn, ay * sn, az * sn, ax * cs, ay * cs, az * cs


@inline
def leave(b, t, fate, bx, bstate, bexit_t, bfate, bexit_x):
    """Body b leaves the run at time t (s) with ``fate``, where it is now."""
    bstate[b] = REMOVED
    bexit_t[b] = t
    bfate[b] = fate
    bexit_x[b, 0] = bx[b, 0]
    bexit_x[b, 1] = bx[b, 1]
    bexit_x[b, 2] = bx[b, 2]


@inline
def move(t1, dt, gx, gy, gz, mux, muy, muz, bodies, mesh, run, abody, na):
    """Stage 1: first half kick, drift and rotation of each active body; a body outside a
    closed side of the domain is lost, one below a panel's mesh is undersize, one past the
    discharge end oversize (``classify``). Returns whether a body left. Bodies are
    independent: a parallel loop."""
    h = 0.5 * dt
    bx, bv, bw, bq, bstate, bmass, binertia = (bodies.x, bodies.v, bodies.w, bodies.q, bodies.state,
                                               bodies.mass, bodies.inertia)
    bforce, btorque, broll, bland, bbound = bodies.force, bodies.torque, bodies.roll, bodies.landing, bodies.bound
    bexit_t, bfate, bexit_x, bpanel = bodies.exit_time, bodies.fate, bodies.exit_position, bodies.panel
    lo, hi, periodic = run.lo, run.hi, run.periodic
    org, tan, nrm, length = mesh.origin, mesh.tangent, mesh.normal, mesh.length
    discharge, wire_r = mesh.par[DISCHARGE], mesh.par[WIRE_R]
    left = 0
    for ia in prange(na):
        b = abody[ia]
        if bstate[b] != ACTIVE:
            continue
        kick(b, h, gx, gy, gz, bv, bw, bq, bmass, binertia, bforce, btorque, broll)
        bx[b, 0] += dt * bv[b, 0]
        bx[b, 1] += dt * bv[b, 1]
        bx[b, 2] += dt * bv[b, 2]
        if CLUMPS:
            qw, qx, qy, qz, wx, wy, wz = midpoint_rotation(
                bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3], binertia[b, 0], binertia[b, 1], binertia[b, 2],
                bw[b, 0], bw[b, 1], bw[b, 2], dt)
            bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3] = qw, qx, qy, qz
            bw[b, 0], bw[b, 1], bw[b, 2] = wx, wy, wz
        if CLOSED:
            for k in range(3):
                if not periodic[k] and (bx[b, k] < lo[k] or bx[b, k] > hi[k]):
                    leave(b, t1, LOST, bx, bstate, bexit_t, bfate, bexit_x)
                    left += 1
        if MESH and bstate[b] == ACTIVE:
            fate, panel = classify(bx[b, 0] - mux, bx[b, 1] - muy, bx[b, 2] - muz, bbound[b],
                                   org, tan, nrm, length, discharge, wire_r)
            if fate != 0:
                if math.isnan(bland[b]):
                    bland[b] = t1
                leave(b, t1, fate, bx, bstate, bexit_t, bfate, bexit_x)
                bpanel[b] = panel
                left += 1
    return left > 0


@inline
def sphere_at(s, b, bx, bq, soff, sx):
    """Put sphere s of body b at the body's centre plus its rotated offset."""
    ox, oy, oz = turn(bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3], soff[s, 0], soff[s, 1], soff[s, 2])
    sx[s, 0] = bx[b, 0] + ox
    sx[s, 1] = bx[b, 1] + oy
    sx[s, 2] = bx[b, 2] + oz


@inline
def place_spheres(bodies, spheres, asph, nsa):
    """Stage 2: spheres follow their body's state and (clumps) its position and orientation
    (a parallel loop)."""
    bx, bq, bstate = bodies.x, bodies.q, bodies.state
    sbody, soff, sx, sactive = spheres.body, spheres.offset, spheres.x, spheres.active
    for ia in prange(nsa):
        s = asph[ia]
        b = sbody[s]
        sactive[s] = bstate[b] == ACTIVE
        if CLUMPS and sactive[s]:
            sphere_at(s, b, bx, bq, soff, sx)


@inline
def release(step, t1, bodies, spheres, run):
    """Stage 3, the feed: release the bodies due by t1 (s), in order, each only where none of
    its spheres overlaps an active sphere; a blocked release is retried every FEED_RETRY
    steps. Returns whether a body joined."""
    counters, order, sx, srad, sactive = run.counters, run.feed_order, spheres.x, spheres.radius, spheres.active
    length0, length1, length2 = run.hi[0] - run.lo[0], run.hi[1] - run.lo[1], run.hi[2] - run.lo[2]
    per0, per1, per2 = run.periodic[0], run.periodic[1], run.periodic[2]
    ns = sx.shape[0]
    changed = False
    while counters[FEED_NEXT] < order.shape[0]:
        b = order[counters[FEED_NEXT]]
        if bodies.release[b] > t1 or (counters[FEED_BLOCKED] > 0 and step % FEED_RETRY != 0):
            break
        free = True
        for s in range(spheres.first[b], spheres.first[b + 1]):
            if CLUMPS:
                sphere_at(s, b, bodies.x, bodies.q, spheres.offset, sx)
            for o in range(ns):
                if not sactive[o]:
                    continue
                dx = min_image(sx[s, 0] - sx[o, 0], length0, per0)
                dy = min_image(sx[s, 1] - sx[o, 1], length1, per1)
                dz = min_image(sx[s, 2] - sx[o, 2], length2, per2)
                reach = srad[s] + srad[o]
                if dx * dx + dy * dy + dz * dz < reach * reach:
                    free = False
                    break
            if not free:
                break
        if not free:
            counters[FEED_BLOCKED] = 1
            break
        counters[FEED_BLOCKED] = 0
        bodies.state[b] = ACTIVE
        for s in range(spheres.first[b], spheres.first[b + 1]):
            sactive[s] = True
        counters[FEED_NEXT] += 1
        counters[REBUILD] = 1
        changed = True
    return changed


@inline
def neighbour_list(skin, bodies, spheres, pairs, run, asph, nsa):
    """Stage 4: rebuild the pair list when asked (a body joined) or when a sphere has moved
    more than half the skin (m) since the last rebuild; periodic bodies are wrapped into the
    domain first. Returns (OK, 0), or (OVERFLOW, the pair capacity needed)."""
    sx, sx0, sactive, counters = spheres.x, spheres.x0, spheres.active, run.counters
    lo, hi, periodic = run.lo, run.hi, run.periodic
    half_skin2 = 0.25 * skin * skin
    rebuild = counters[REBUILD] != 0
    if not rebuild:
        moved = 0
        for ia in prange(nsa):
            s = asph[ia]
            if sactive[s]:
                dx = sx[s, 0] - sx0[s, 0]
                dy = sx[s, 1] - sx0[s, 1]
                dz = sx[s, 2] - sx0[s, 2]
                if dx * dx + dy * dy + dz * dz > half_skin2:
                    moved += 1
        rebuild = moved > 0
    if not rebuild:
        return OK, 0
    ns = sx.shape[0]
    if PERIODIC:
        bx = bodies.x
        for b in range(bx.shape[0]):
            if bodies.state[b] == ACTIVE:
                for k in range(3):
                    if periodic[k]:
                        bx[b, k] -= (hi[k] - lo[k]) * math.floor((bx[b, k] - lo[k]) / (hi[k] - lo[k]))
        if CLUMPS:
            for s in range(ns):
                if sactive[s]:
                    sphere_at(s, spheres.body[s], bodies.x, bodies.q, spheres.offset, sx)
    glo = lo.copy()
    ghi = hi.copy()
    if not (PERIODIC or CLOSED):           # an open domain: the grid spans the spheres
        for k in range(3):
            glo[k], ghi[k] = math.inf, -math.inf
        for s in range(ns):
            if sactive[s]:
                for k in range(3):
                    glo[k] = min(glo[k], sx[s, k])
                    ghi[k] = max(ghi[k], sx[s, k])
        for k in range(3):
            ghi[k] = max(ghi[k], glo[k] + 1e-12)
    count = build_pairs(sx, spheres.radius, spheres.body, sactive, glo, ghi, periodic, skin, CLUMPS,
                        FRICTION, pairs.start, pairs.j, pairs.history, pairs.new_start, pairs.new_j,
                        pairs.new_history)
    if count > pairs.new_j.shape[0]:
        return OVERFLOW, count
    pairs.start[:] = pairs.new_start
    pairs.j[:count] = pairs.new_j[:count]
    if FRICTION:
        pairs.history[:count] = pairs.new_history[:count]
    counters[PAIR_COUNT] = count
    counters[REBUILD] = 0
    counters[REBUILDS] += 1
    for s in range(ns):
        sx0[s, 0], sx0[s, 1], sx0[s, 2] = sx[s, 0], sx[s, 1], sx[s, 2]
    return OK, 0


@inline
def clear_forces(bodies, abody, na):
    """Stage 5: zero the force, torque and rolling capacity of the active bodies."""
    for ia in range(na):
        b = abody[ia]
        if bodies.state[b] == ACTIVE:
            for k in range(3):
                bodies.force[b, k] = 0.0
                bodies.torque[b, k] = 0.0
            if ROLLING:
                bodies.roll[b] = 0.0


@inline
def separation(i, j, sx, srad, length0, length1, length2, per0, per1, per2):
    """Listed spheres i and j: x_i − x_j (m, the shortest periodic image), its square (m²) and
    the sum of their radii (m); they touch where r2 < rs²."""
    dx = sx[i, 0] - sx[j, 0]
    dy = sx[i, 1] - sx[j, 1]
    dz = sx[i, 2] - sx[j, 2]
    rs = srad[i] + srad[j]
    if PERIODIC:
        dx = min_image(dx, length0, per0)
        dy = min_image(dy, length1, per1)
        dz = min_image(dz, length2, per2)
    return dx, dy, dz, dx * dx + dy * dy + dz * dz, rs


@inline
def pair_contact(i, j, dx, dy, dz, r2, dt, bx, bv, bw, bmass, sx, srad, sbody, smat, estar, gstar,
                 damp, mu, mur, h0, h1, h2):
    """The contact of touching spheres i and j at separation (dx, dy, dz), r2 (``separation``):
    (overlap / smaller radius, force on i (N), torque on i's body and the torque to subtract
    from j's (N m), rolling capacities of both (N m), new spring (m)). Every number is read
    before the first branch: no array is touched inside one (module docstring)."""
    ri, rj = srad[i], srad[j]
    bi, bj = body_of(sbody, i), body_of(sbody, j)
    mi, mj = smat[i], smat[j]
    cix = ciy = ciz = cjx = cjy = cjz = 0.0
    if CLUMPS:
        cix, ciy, ciz = sx[i, 0] - bx[bi, 0], sx[i, 1] - bx[bi, 1], sx[i, 2] - bx[bi, 2]
        cjx, cjy, cjz = sx[j, 0] - bx[bj, 0], sx[j, 1] - bx[bj, 1], sx[j, 2] - bx[bj, 2]
    wix, wiy, wiz = bw[bi, 0], bw[bi, 1], bw[bi, 2]
    wjx, wjy, wjz = bw[bj, 0], bw[bj, 1], bw[bj, 2]
    vix, viy, viz = bv[bi, 0], bv[bi, 1], bv[bi, 2]
    vjx, vjy, vjz = bv[bj, 0], bv[bj, 1], bv[bj, 2]
    mass_i, mass_j = bmass[bi], bmass[bj]
    e_star, g_star, damping, mu_s = estar[mi, mj], gstar[mi, mj], damp[mi, mj], mu[mi, mj]
    mu_r = mur[mi, mj] if ROLLING else 0.0
    rs = ri + rj
    dist = math.sqrt(r2)
    if dist > 1e-9 * rs:
        nx, ny, nz = dx / dist, dy / dist, dz / dist
    else:
        nx, ny, nz = 0.0, 0.0, 1.0
    delta = rs - dist
    ratio = delta / min(ri, rj)
    li = ri - 0.5 * delta
    lj = rj - 0.5 * delta
    aix, aiy, aiz = -li * nx, -li * ny, -li * nz
    ajx, ajy, ajz = lj * nx, lj * ny, lj * nz
    if CLUMPS:
        aix += cix
        aiy += ciy
        aiz += ciz
        ajx += cjx
        ajy += cjy
        ajz += cjz
    vx = (vix + wiy * aiz - wiz * aiy) - (vjx + wjy * ajz - wjz * ajy)
    vy = (viy + wiz * aix - wix * aiz) - (vjy + wjz * ajx - wjx * ajz)
    vz = (viz + wix * aiy - wiy * aix) - (vjz + wjx * ajy - wjy * ajx)
    fn, fx, fy, fz, hx, hy, hz = hertz_mindlin(
        delta, nx, ny, nz, vx, vy, vz, ri * rj / rs, mass_i * mass_j / (mass_i + mass_j),
        e_star, g_star, damping, mu_s, FRICTION, h0, h1, h2, dt)
    roll_i = mu_r * fn * li if ROLLING else 0.0    # |T| = μ_r F_n R on each (Eq. 7)
    roll_j = mu_r * fn * lj if ROLLING else 0.0
    return (ratio, fx, fy, fz, aiy * fz - aiz * fy, aiz * fx - aix * fz, aix * fy - aiy * fx,
            ajy * fz - ajz * fy, ajz * fx - ajx * fz, ajx * fy - ajy * fx, roll_i, roll_j, hx, hy, hz)


@inline
def pair_forces(dt, overlap_limit, max_ratio, bodies, spheres, pairs, materials, run, asph, nsa):
    """Stage 6: Hertz–Mindlin forces of the listed sphere pairs in contact, added to both
    bodies; the spring of a pair apart is reset. Returns (status, sphere, largest overlap
    ratio): OVERLAP when an overlap exceeds ``overlap_limit`` of the smaller radius."""
    bx, bv, bw, bmass = bodies.x, bodies.v, bodies.w, bodies.mass
    bforce, btorque, broll = bodies.force, bodies.torque, bodies.roll
    sx, srad, sbody, smat, sactive = spheres.x, spheres.radius, spheres.body, spheres.material, spheres.active
    pstart, pj, phist = pairs.start, pairs.j, pairs.history
    estar, gstar, damp, mu, mur = materials.estar, materials.gstar, materials.damp, materials.mu, materials.mur
    length0, length1, length2 = run.hi[0] - run.lo[0], run.hi[1] - run.lo[1], run.hi[2] - run.lo[2]
    per0, per1, per2 = run.periodic[0], run.periodic[1], run.periodic[2]
    for ia in range(nsa):
        i = asph[ia]
        if not sactive[i]:
            continue
        bi = body_of(sbody, i)
        for p in range(pstart[i], pstart[i + 1]):
            j = pj[p]
            if not sactive[j]:
                continue
            dx, dy, dz, r2, rs = separation(i, j, sx, srad, length0, length1, length2, per0, per1, per2)
            if r2 >= rs * rs:
                if FRICTION:
                    phist[p, 0], phist[p, 1], phist[p, 2] = 0.0, 0.0, 0.0
                continue
            h0, h1, h2 = 0.0, 0.0, 0.0
            if FRICTION:
                h0, h1, h2 = phist[p, 0], phist[p, 1], phist[p, 2]
            ratio, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, roll_i, roll_j, hx, hy, hz = pair_contact(
                i, j, dx, dy, dz, r2, dt, bx, bv, bw, bmass, sx, srad, sbody, smat, estar, gstar, damp,
                mu, mur, h0, h1, h2)
            if ratio > max_ratio:
                max_ratio = ratio
                if ratio > overlap_limit:
                    return OVERLAP, i, max_ratio
            if FRICTION:
                phist[p, 0], phist[p, 1], phist[p, 2] = hx, hy, hz
            bj = body_of(sbody, j)
            bforce[bi, 0] += fx
            bforce[bi, 1] += fy
            bforce[bi, 2] += fz
            bforce[bj, 0] -= fx
            bforce[bj, 1] -= fy
            bforce[bj, 2] -= fz
            btorque[bi, 0] += tix
            btorque[bi, 1] += tiy
            btorque[bi, 2] += tiz
            btorque[bj, 0] -= tjx
            btorque[bj, 1] -= tjy
            btorque[bj, 2] -= tjz
            if ROLLING:
                broll[bi] += roll_i
                broll[bj] += roll_j
    return OK, -1, max_ratio


@inline
def wall_place(walls, w, t1):
    """Plane w at time t1 (s): a point of it (m) and its velocity (m/s), moved by its vibration."""
    px, py, pz = walls.point[w, 0], walls.point[w, 1], walls.point[w, 2]
    uvx, uvy, uvz = 0.0, 0.0, 0.0
    if MOVING:
        om = walls.omega[w]
        sn = math.sin(om * t1)
        cs = om * math.cos(om * t1)
        px += walls.amplitude[w, 0] * sn
        py += walls.amplitude[w, 1] * sn
        pz += walls.amplitude[w, 2] * sn
        uvx, uvy, uvz = walls.amplitude[w, 0] * cs, walls.amplitude[w, 1] * cs, walls.amplitude[w, 2] * cs
    return px, py, pz, uvx, uvy, uvz


@inline
def wall_forces(t1, dt, overlap_limit, max_ratio, bodies, spheres, walls, materials, asph, nsa):
    """Stage 7: forces of the planes (moving with their vibration at time t1, s) on the
    active spheres. Returns (status, sphere, largest overlap ratio) as ``pair_forces``."""
    sx, srad, sactive, whist = spheres.x, spheres.radius, spheres.active, walls.history
    for w in range(walls.point.shape[0]):
        px, py, pz, uvx, uvy, uvz = wall_place(walls, w, t1)
        nx, ny, nz = walls.normal[w, 0], walls.normal[w, 1], walls.normal[w, 2]
        mw = walls.material[w]
        for ia in range(nsa):
            i = asph[ia]
            if not sactive[i]:
                continue
            ri = srad[i]
            d = (sx[i, 0] - px) * nx + (sx[i, 1] - py) * ny + (sx[i, 2] - pz) * nz
            if d >= ri or d <= -ri:
                if FRICTION:
                    whist[i, w, 0] = 0.0
                    whist[i, w, 1] = 0.0
                    whist[i, w, 2] = 0.0
                continue
            delta = ri - d
            ratio = delta / ri
            if ratio > max_ratio:
                max_ratio = ratio
                if ratio > overlap_limit:
                    return OVERLAP, i, max_ratio
            h0, h1, h2 = 0.0, 0.0, 0.0
            if FRICTION:
                h0, h1, h2 = whist[i, w, 0], whist[i, w, 1], whist[i, w, 2]
            hx, hy, hz = flat_contact(i, nx, ny, nz, delta, d, uvx, uvy, uvz, mw, h0, h1, h2, dt,
                                      bodies, spheres, materials)
            if FRICTION:
                whist[i, w, 0], whist[i, w, 1], whist[i, w, 2] = hx, hy, hz
    return OK, -1, max_ratio


@inline
def free_wire_slots(i, ids, nc, mids, mhist):
    """Free sphere i's history slots of the wires it no longer touches (``ids[:nc]``: those it
    touches now)."""
    for sl in range(MAX_WIRE_CONTACTS):
        if mids[i, sl] >= 0:
            touched = False
            for c in range(nc):
                if ids[c] == mids[i, sl]:
                    touched = True
            if not touched:
                mids[i, sl] = -1
                mhist[i, sl, 0] = 0.0
                mhist[i, sl, 1] = 0.0
                mhist[i, sl, 2] = 0.0


@inline
def wire_slot(i, wire, mids):
    """Sphere i's history slot of ``wire``: the one it holds, else the first free one, taken."""
    slot = -1
    for sl in range(MAX_WIRE_CONTACTS):
        if mids[i, sl] == wire:
            slot = sl
    if slot < 0:
        for sl in range(MAX_WIRE_CONTACTS):
            if mids[i, sl] < 0:
                slot = sl
                mids[i, sl] = wire
                break
    return slot


@inline
def mesh_forces(t1, dt, overlap_limit, max_ratio, mux, muy, muz, mvx, mvy, mvz, bodies, spheres,
                mesh, materials, asph, nsa):
    """Stage 8: forces of the wires each active sphere touches (the screen displaced by mu,
    moving at mv); the first touch sets the body's landing time; the spring of a wire no
    longer touched is freed. Returns (status, sphere, largest overlap ratio)."""
    sx, srad, sbody, sactive = spheres.x, spheres.radius, spheres.body, spheres.active
    mids, mhist, cid, cgeo = mesh.ids, mesh.history, mesh.cid, mesh.cgeo
    for ia in range(nsa):
        i = asph[ia]
        if not sactive[i]:
            continue
        nc = wire_contacts(sx[i, 0] - mux, sx[i, 1] - muy, sx[i, 2] - muz, srad[i],
                           mesh.origin, mesh.tangent, mesh.normal, mesh.length, mesh.par, cid, cgeo)
        if nc > 0 and math.isnan(bodies.landing[sbody[i]]):
            bodies.landing[sbody[i]] = t1
        if FRICTION:
            free_wire_slots(i, cid, nc, mids, mhist)
        for c in range(nc):
            delta = cgeo[c, 3]
            ratio = delta / srad[i]
            if ratio > max_ratio:
                max_ratio = ratio
                if ratio > overlap_limit:
                    return OVERLAP, i, max_ratio
            slot = -1
            h0, h1, h2 = 0.0, 0.0, 0.0
            if FRICTION:
                slot = wire_slot(i, cid[c], mids)
                h0, h1, h2 = mhist[i, slot, 0], mhist[i, slot, 1], mhist[i, slot, 2]
            hx, hy, hz = flat_contact(i, cgeo[c, 0], cgeo[c, 1], cgeo[c, 2], delta, cgeo[c, 4],
                                      mvx, mvy, mvz, mesh.material, h0, h1, h2, dt, bodies, spheres,
                                      materials)
            if FRICTION:
                mhist[i, slot, 0], mhist[i, slot, 1], mhist[i, slot, 2] = hx, hy, hz
    return OK, -1, max_ratio


@inline
def final_kick(dt, gx, gy, gz, bodies, abody, na, finite):
    """Stage 9: second half kick of the active bodies (a parallel loop; ``finite``: scratch
    per body). Returns (NAN, body) for the first body whose velocity or angular velocity is
    no longer finite, else (OK, −1)."""
    bv, bw, bq, bmass, binertia = bodies.v, bodies.w, bodies.q, bodies.mass, bodies.inertia
    bforce, btorque, broll, bstate = bodies.force, bodies.torque, bodies.roll, bodies.state
    bad = 0
    for ia in prange(na):
        b = abody[ia]
        finite[ia] = True
        if bstate[b] != ACTIVE:
            continue
        kick(b, 0.5 * dt, gx, gy, gz, bv, bw, bq, bmass, binertia, bforce, btorque, broll)
        if not (math.isfinite(bv[b, 0]) and math.isfinite(bv[b, 1]) and math.isfinite(bv[b, 2])
                and math.isfinite(bw[b, 0]) and math.isfinite(bw[b, 1]) and math.isfinite(bw[b, 2])):
            finite[ia] = False
            bad += 1
    if bad > 0:
        for ia in range(na):
            if not finite[ia]:
                return NAN, abody[ia]
    return OK, -1


@inline
def body_pair_slots(sbody, pstart, pj, nb, bstart, bentry, powner):
    """Per body, the listed pairs it takes part in, in ascending pair order, as entries 2p (the
    pair's first sphere is the body's) or 2p + 1 (its second) in bentry[bstart[b]:bstart[b+1]];
    powner[p]: the first sphere of pair p."""
    ns = pstart.shape[0] - 1
    for b in range(nb + 1):
        bstart[b] = 0
    for i in range(ns):
        for p in range(pstart[i], pstart[i + 1]):
            powner[p] = i
            bstart[sbody[i] + 1] += 1
            bstart[sbody[pj[p]] + 1] += 1
    for b in range(nb):
        bstart[b + 1] += bstart[b]
    fill = bstart[:nb].copy()
    for i in range(ns):
        for p in range(pstart[i], pstart[i + 1]):
            bi, bj = sbody[i], sbody[pj[p]]
            bentry[fill[bi]] = 2 * p
            fill[bi] += 1
            bentry[fill[bj]] = 2 * p + 1
            fill[bj] += 1


@inline
def pair_slots(dt, bodies, spheres, pairs, materials, run, asph, nsa, touch, slot, ratio, top):
    """Stage 6 with threads: each active sphere's listed pairs, contact by contact, into the
    pair's slots (touch, slot: force, both torques, both rolling capacities; ratio: overlap /
    smaller radius); top[ia]: the largest ratio of the ia-th active sphere."""
    bx, bv, bw, bmass = bodies.x, bodies.v, bodies.w, bodies.mass
    sx, srad, sbody, smat, sactive = spheres.x, spheres.radius, spheres.body, spheres.material, spheres.active
    pstart, pj, phist = pairs.start, pairs.j, pairs.history
    estar, gstar, damp, mu, mur = materials.estar, materials.gstar, materials.damp, materials.mu, materials.mur
    length0, length1, length2 = run.hi[0] - run.lo[0], run.hi[1] - run.lo[1], run.hi[2] - run.lo[2]
    per0, per1, per2 = run.periodic[0], run.periodic[1], run.periodic[2]
    for ia in prange(nsa):
        i = asph[ia]
        m = 0.0
        for p in range(pstart[i], pstart[i + 1]):
            j = pj[p]
            touch[p] = False
            if not sactive[j]:
                continue
            dx, dy, dz, r2, rs = separation(i, j, sx, srad, length0, length1, length2, per0, per1, per2)
            if r2 >= rs * rs:
                if FRICTION:
                    phist[p, 0], phist[p, 1], phist[p, 2] = 0.0, 0.0, 0.0
                continue
            h0, h1, h2 = 0.0, 0.0, 0.0
            if FRICTION:
                h0, h1, h2 = phist[p, 0], phist[p, 1], phist[p, 2]
            r, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, roll_i, roll_j, hx, hy, hz = pair_contact(
                i, j, dx, dy, dz, r2, dt, bx, bv, bw, bmass, sx, srad, sbody, smat, estar, gstar, damp,
                mu, mur, h0, h1, h2)
            if FRICTION:
                phist[p, 0], phist[p, 1], phist[p, 2] = hx, hy, hz
            touch[p] = True
            ratio[p] = r
            m = max(m, r)
            slot[p, 0], slot[p, 1], slot[p, 2] = fx, fy, fz
            slot[p, 3], slot[p, 4], slot[p, 5] = tix, tiy, tiz
            slot[p, 6], slot[p, 7], slot[p, 8] = tjx, tjy, tjz
            slot[p, 9], slot[p, 10] = roll_i, roll_j
        top[ia] = m


@inline
def wall_slots(t1, dt, bodies, spheres, walls, materials, asph, nsa, touch, slot, ratio, top):
    """Stage 7 with threads: each active sphere against each plane, into the (sphere, wall)
    slots (force, torque, rolling capacity; ratio: overlap / radius)."""
    bx, bv, bw, bmass = bodies.x, bodies.v, bodies.w, bodies.mass
    sx, srad, sbody, smat = spheres.x, spheres.radius, spheres.body, spheres.material
    estar, gstar, damp, mu, mur = materials.estar, materials.gstar, materials.damp, materials.mu, materials.mur
    whist, wmat, wn = walls.history, walls.material, walls.normal
    nw = walls.point.shape[0]
    place = np.empty((nw, 6))
    for w in range(nw):
        px, py, pz, uvx, uvy, uvz = wall_place(walls, w, t1)
        place[w, 0], place[w, 1], place[w, 2], place[w, 3], place[w, 4], place[w, 5] = px, py, pz, uvx, uvy, uvz
    for ia in prange(nsa):
        i = asph[ia]
        ri = srad[i]
        m = 0.0
        for w in range(nw):
            touch[i, w] = False
            nx, ny, nz = wn[w, 0], wn[w, 1], wn[w, 2]
            d = (sx[i, 0] - place[w, 0]) * nx + (sx[i, 1] - place[w, 1]) * ny + (sx[i, 2] - place[w, 2]) * nz
            if d >= ri or d <= -ri:
                if FRICTION:
                    whist[i, w, 0] = 0.0
                    whist[i, w, 1] = 0.0
                    whist[i, w, 2] = 0.0
                continue
            delta = ri - d
            ratio[i, w] = delta / ri
            m = max(m, ratio[i, w])
            h0, h1, h2 = 0.0, 0.0, 0.0
            if FRICTION:
                h0, h1, h2 = whist[i, w, 0], whist[i, w, 1], whist[i, w, 2]
            fx, fy, fz, tx, ty, tz, roll, hx, hy, hz = flat_force(
                i, nx, ny, nz, delta, d, place[w, 3], place[w, 4], place[w, 5], wmat[w], h0, h1, h2, dt,
                bx, bv, bw, bmass, sx, sbody, smat, estar, gstar, damp, mu, mur)
            if FRICTION:
                whist[i, w, 0], whist[i, w, 1], whist[i, w, 2] = hx, hy, hz
            touch[i, w] = True
            slot[i, w, 0], slot[i, w, 1], slot[i, w, 2] = fx, fy, fz
            slot[i, w, 3], slot[i, w, 4], slot[i, w, 5], slot[i, w, 6] = tx, ty, tz, roll
        top[ia] = m


@inline
def mesh_slots(t1, dt, mux, muy, muz, mvx, mvy, mvz, bodies, spheres, mesh, materials, asph, nsa,
               count, slot, ratio, top, cid, cgeo):
    """Stage 8 with threads: each active sphere's wire contacts into its slots (count[i] of
    them: force, torque, rolling capacity; ratio: overlap / radius); cid, cgeo: scratch per
    sphere. The first touch sets the body's landing time."""
    bx, bv, bw, bmass, bland = bodies.x, bodies.v, bodies.w, bodies.mass, bodies.landing
    sx, srad, sbody, smat = spheres.x, spheres.radius, spheres.body, spheres.material
    estar, gstar, damp, mu, mur = materials.estar, materials.gstar, materials.damp, materials.mu, materials.mur
    mids, mhist, mmat = mesh.ids, mesh.history, mesh.material
    org, tan, nrm, length, par = mesh.origin, mesh.tangent, mesh.normal, mesh.length, mesh.par
    for ia in prange(nsa):
        i = asph[ia]
        ids, geo = cid[i], cgeo[i]
        nc = wire_contacts(sx[i, 0] - mux, sx[i, 1] - muy, sx[i, 2] - muz, srad[i], org, tan, nrm,
                           length, par, ids, geo)
        count[i] = nc
        if nc > 0 and math.isnan(bland[sbody[i]]):
            bland[sbody[i]] = t1             # every sphere of the body writes the same time
        if FRICTION:
            free_wire_slots(i, ids, nc, mids, mhist)
        m = 0.0
        for c in range(nc):
            delta = geo[c, 3]
            ratio[i, c] = delta / srad[i]
            m = max(m, ratio[i, c])
            sl_ = -1
            h0, h1, h2 = 0.0, 0.0, 0.0
            if FRICTION:
                sl_ = wire_slot(i, ids[c], mids)
                h0, h1, h2 = mhist[i, sl_, 0], mhist[i, sl_, 1], mhist[i, sl_, 2]
            fx, fy, fz, tx, ty, tz, roll, hx, hy, hz = flat_force(
                i, geo[c, 0], geo[c, 1], geo[c, 2], delta, geo[c, 4], mvx, mvy, mvz, mmat, h0, h1, h2, dt,
                bx, bv, bw, bmass, sx, sbody, smat, estar, gstar, damp, mu, mur)
            if FRICTION:
                mhist[i, sl_, 0], mhist[i, sl_, 1], mhist[i, sl_, 2] = hx, hy, hz
            slot[i, c, 0], slot[i, c, 1], slot[i, c, 2] = fx, fy, fz
            slot[i, c, 3], slot[i, c, 4], slot[i, c, 5], slot[i, c, 6] = tx, ty, tz, roll
        top[ia] = m


@inline
def gather_forces(bodies, spheres, abody, na, bstart, bentry, powner, ptouch, pslot, wtouch, wslot,
                  mcount, mslot):
    """Stages 5-8 summed per body (a parallel loop over bodies): zero, then its pair slots in
    ascending pair order, its plane slots (plane by plane, sphere by sphere) and its wire slots
    (sphere by sphere, contact by contact): the order in which the serial step adds them."""
    bforce, btorque, broll, bstate = bodies.force, bodies.torque, bodies.roll, bodies.state
    first, sactive = spheres.first, spheres.active
    nw = wtouch.shape[1]
    for ia in prange(na):
        b = abody[ia]
        if bstate[b] != ACTIVE:
            continue
        f0 = f1 = f2 = q0 = q1 = q2 = r = 0.0
        if PAIRS:
            for e in range(bstart[b], bstart[b + 1]):
                p = bentry[e] >> 1
                if not (ptouch[p] and sactive[powner[p]]):
                    continue
                if bentry[e] & 1 == 0:
                    f0 += pslot[p, 0]
                    f1 += pslot[p, 1]
                    f2 += pslot[p, 2]
                    q0 += pslot[p, 3]
                    q1 += pslot[p, 4]
                    q2 += pslot[p, 5]
                    r += pslot[p, 9]
                else:
                    f0 -= pslot[p, 0]
                    f1 -= pslot[p, 1]
                    f2 -= pslot[p, 2]
                    q0 -= pslot[p, 6]
                    q1 -= pslot[p, 7]
                    q2 -= pslot[p, 8]
                    r += pslot[p, 10]
        if WALLS:
            for w in range(nw):
                for s in range(first[b], first[b + 1]):
                    if sactive[s] and wtouch[s, w]:
                        f0 += wslot[s, w, 0]
                        f1 += wslot[s, w, 1]
                        f2 += wslot[s, w, 2]
                        q0 += wslot[s, w, 3]
                        q1 += wslot[s, w, 4]
                        q2 += wslot[s, w, 5]
                        r += wslot[s, w, 6]
        if MESH:
            for s in range(first[b], first[b + 1]):
                if sactive[s]:
                    for c in range(mcount[s]):
                        f0 += mslot[s, c, 0]
                        f1 += mslot[s, c, 1]
                        f2 += mslot[s, c, 2]
                        q0 += mslot[s, c, 3]
                        q1 += mslot[s, c, 4]
                        q2 += mslot[s, c, 5]
                        r += mslot[s, c, 6]
        bforce[b, 0], bforce[b, 1], bforce[b, 2] = f0, f1, f2
        btorque[b, 0], btorque[b, 1], btorque[b, 2] = q0, q1, q2
        if ROLLING:
            broll[b] = r


#: the decorator of ``advance``: parallel loops on numba's threads in a PARALLEL copy
step_kernel = parallel_kernel if PARALLEL else kernel


@inline
def largest(top, n):
    """The largest of top[:n] (0 when n = 0), a parallel reduction (a maximum: any order)."""
    m = 0.0
    for k in prange(n):
        m = max(m, top[k])
    return m


@inline
def first_over(limit, asph, nsa, pstart, ptouch, pratio):
    """The first active sphere (in the serial order of the pair stage) with a pair whose overlap
    ratio exceeds ``limit``, and that ratio."""
    for ia in range(nsa):
        i = asph[ia]
        for p in range(pstart[i], pstart[i + 1]):
            if ptouch[p] and pratio[p] > limit:
                return i, pratio[p]
    return -1, 0.0


@step_kernel
def advance(nsteps, t0, dt, resume, skin, overlap_limit, bodies, spheres, pairs, walls, mesh,
            materials, run):
    """Advance ``nsteps`` steps of ``dt`` (s) from time ``t0`` (s); the records are those of
    ``dem.core.kernels.records``. Returns (status, index, steps done, largest overlap ratio); on
    OVERFLOW ``index`` is the pair capacity needed and the call must be repeated with
    ``resume=True`` (the interrupted step goes on at its neighbour list)."""
    gx, gy, gz = run.gravity[0], run.gravity[1], run.gravity[2]
    max_ratio = 0.0
    mux = muy = muz = mvx = mvy = mvz = 0.0
    nb, ns, nw, cap = bodies.state.shape[0], spheres.active.shape[0], walls.point.shape[0], pairs.j.shape[0]
    abody = np.empty(nb, np.int64)
    asph = np.empty(ns, np.int64)
    na, nsa = active_lists(bodies, spheres, abody, asph)
    finite = np.empty(nb, np.bool_)
    # the slots of the threaded force stages (tiny when PARALLEL is off)
    pn, sn = (cap, ns) if PARALLEL else (1, 1)
    ptouch, pslot, pratio, powner = np.zeros(pn, np.bool_), np.empty((pn, 11)), np.empty(pn), np.empty(pn, np.int64)
    bstart, bentry = np.zeros(nb + 1 if PARALLEL else 1, np.int64), np.empty(2 * pn, np.int64)
    top = np.empty(sn)
    wtouch, wslot, wratio = np.zeros((sn, nw), np.bool_), np.empty((sn, nw, 7)), np.empty((sn, nw))
    mcount, mslot, mratio = np.zeros(sn, np.int64), np.empty((sn, MAX_WIRE_CONTACTS, 7)), np.empty((sn, MAX_WIRE_CONTACTS))
    cid, cgeo = np.empty((sn, MAX_WIRE_CONTACTS), np.int64), np.empty((sn, MAX_WIRE_CONTACTS, 5))
    if PARALLEL and PAIRS:
        body_pair_slots(spheres.body, pairs.start, pairs.j, nb, bstart, bentry, powner)
    for step in range(nsteps):
        t1 = t0 + (step + 1) * dt
        if MESH:
            mux, muy, muz, mvx, mvy, mvz = screen_motion(mesh, t1)
        if not (resume and step == 0):
            changed = move(t1, dt, gx, gy, gz, mux, muy, muz, bodies, mesh, run, abody, na)
            if CLUMPS or CLOSED or MESH:
                place_spheres(bodies, spheres, asph, nsa)
            if FEED:
                changed = release(step, t1, bodies, spheres, run) or changed
            if changed:                  # bodies left or joined: the active lists again
                na, nsa = active_lists(bodies, spheres, abody, asph)
        if PAIRS:
            rebuilds = run.counters[REBUILDS]
            status, needed = neighbour_list(skin, bodies, spheres, pairs, run, asph, nsa)
            if status != OK:
                return status, needed, step, max_ratio
            if PARALLEL and run.counters[REBUILDS] != rebuilds:
                body_pair_slots(spheres.body, pairs.start, pairs.j, nb, bstart, bentry, powner)
        if PARALLEL:
            if PAIRS:
                pair_slots(dt, bodies, spheres, pairs, materials, run, asph, nsa, ptouch, pslot, pratio, top)
                m = largest(top, nsa)
                if m > overlap_limit:
                    i, r = first_over(overlap_limit, asph, nsa, pairs.start, ptouch, pratio)
                    return OVERLAP, i, step, r
                max_ratio = max(max_ratio, m)
            if WALLS:
                wall_slots(t1, dt, bodies, spheres, walls, materials, asph, nsa, wtouch, wslot, wratio, top)
                m = largest(top, nsa)
                if m > overlap_limit:
                    for w in range(nw):
                        for ia in range(nsa):
                            if wtouch[asph[ia], w] and wratio[asph[ia], w] > overlap_limit:
                                return OVERLAP, asph[ia], step, wratio[asph[ia], w]
                max_ratio = max(max_ratio, m)
            if MESH:
                mesh_slots(t1, dt, mux, muy, muz, mvx, mvy, mvz, bodies, spheres, mesh, materials, asph,
                           nsa, mcount, mslot, mratio, top, cid, cgeo)
                m = largest(top, nsa)
                if m > overlap_limit:
                    for ia in range(nsa):
                        for c in range(mcount[asph[ia]]):
                            if mratio[asph[ia], c] > overlap_limit:
                                return OVERLAP, asph[ia], step, mratio[asph[ia], c]
                max_ratio = max(max_ratio, m)
            gather_forces(bodies, spheres, abody, na, bstart, bentry, powner, ptouch, pslot, wtouch, wslot,
                          mcount, mslot)
        else:
            clear_forces(bodies, abody, na)
            if PAIRS:
                status, index, max_ratio = pair_forces(dt, overlap_limit, max_ratio, bodies, spheres,
                                                       pairs, materials, run, asph, nsa)
                if status != OK:
                    return status, index, step, max_ratio
            if WALLS:
                status, index, max_ratio = wall_forces(t1, dt, overlap_limit, max_ratio, bodies, spheres,
                                                       walls, materials, asph, nsa)
                if status != OK:
                    return status, index, step, max_ratio
            if MESH:
                status, index, max_ratio = mesh_forces(t1, dt, overlap_limit, max_ratio, mux, muy, muz,
                                                       mvx, mvy, mvz, bodies, spheres, mesh, materials,
                                                       asph, nsa)
                if status != OK:
                    return status, index, step, max_ratio
        status, index = final_kick(dt, gx, gy, gz, bodies, abody, na, finite)
        if status != OK:
            return status, index, step, max_ratio
    return OK, -1, nsteps, max_ratio
