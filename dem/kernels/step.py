"""The step, written once for every effect; ``dem.kernels.compiled`` makes one copy of this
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
"""
import math

import numpy as np

from dem.kernels.contact import hertz_mindlin
from dem.kernels.jit import inline, kernel
from dem.kernels.mesh import DISCHARGE, MAX_WIRE_CONTACTS, WIRE_R, classify, wire_contacts
from dem.kernels.neighbours import build_pairs, min_image
from dem.kernels.records import (ACTIVE, FEED_BLOCKED, FEED_NEXT, FEED_RETRY, LOST, MOTION_OMEGA,
                                 MOTION_X, MOTION_Y, MOTION_Z, NAN, OK, OVERFLOW, OVERLAP, PAIR_COUNT,
                                 REBUILD, REBUILDS, REMOVED)
from dem.kernels.rigid import inverse_inertia_apply, midpoint_rotation, rotate

#: the effect switches (dem.scene.Effects): frozen constants of each generated copy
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
#: each switch and the dem.scene.Effects field it is set from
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
def kick(b, h, gx, gy, gz, bodies):
    """Half kick (h = dt/2, s) of body b. Rolling friction (capacity ``roll[b]`` = Σ μ_r F_n R,
    N m) opposes the resulting spin and may stop it, never reverse it."""
    bv, bw, bq, binertia = bodies.v, bodies.w, bodies.q, bodies.inertia
    bforce, btorque, broll = bodies.force, bodies.torque, bodies.roll
    inv_m = 1.0 / bodies.mass[b]
    bv[b, 0] += h * (bforce[b, 0] * inv_m + gx)
    bv[b, 1] += h * (bforce[b, 1] * inv_m + gy)
    bv[b, 2] += h * (bforce[b, 2] * inv_m + gz)
    if CLUMPS:
        dwx, dwy, dwz = inverse_inertia_apply(bq[b], binertia[b], h * btorque[b, 0],
                                              h * btorque[b, 1], h * btorque[b, 2])
    else:
        k = h / binertia[b, 0]
        dwx, dwy, dwz = k * btorque[b, 0], k * btorque[b, 1], k * btorque[b, 2]
    wx, wy, wz = bw[b, 0] + dwx, bw[b, 1] + dwy, bw[b, 2] + dwz
    if ROLLING and broll[b] > 0.0:
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        if wn > 0.0:
            m = h * broll[b] / wn          # torque impulse per unit ω, along −ω̂
            if CLUMPS:
                ex, ey, ez = inverse_inertia_apply(bq[b], binertia[b], -m * wx, -m * wy, -m * wz)
            else:
                k = m / binertia[b, 0]
                ex, ey, ez = -k * wx, -k * wy, -k * wz
            dc = (ex * wx + ey * wy + ez * wz) / wn
            if wn + dc <= 0.0:
                wx, wy, wz = 0.0, 0.0, 0.0
            else:
                wx, wy, wz = wx + ex, wy + ey, wz + ez
    bw[b, 0], bw[b, 1], bw[b, 2] = wx, wy, wz


@inline
def flat_contact(i, nx, ny, nz, delta, arm, uvx, uvy, uvz, mw, h0, h1, h2, dt, bodies, spheres,
                 materials):
    """Sphere i on a flat surface (plane or wire: R* = R_i, m* = body mass) of material mw
    moving at (uvx, uvy, uvz) m/s; unit normal n towards the sphere, ``arm`` = distance (m)
    from the sphere's centre to the contact point. Adds force and torques to the body and
    returns the new tangential spring (zeros without friction)."""
    bx, bv, bw = bodies.x, bodies.v, bodies.w
    bforce, btorque, broll = bodies.force, bodies.torque, bodies.roll
    sx = spheres.x
    bi = spheres.body[i]
    mi = spheres.material[i]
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
        delta, nx, ny, nz, vx, vy, vz, ri_, bodies.mass[bi], materials.estar[mi, mw],
        materials.gstar[mi, mw], materials.damp[mi, mw], materials.mu[mi, mw], FRICTION, h0, h1, h2, dt)
    bforce[bi, 0] += fx
    bforce[bi, 1] += fy
    bforce[bi, 2] += fz
    btorque[bi, 0] += aiy * fz - aiz * fy
    btorque[bi, 1] += aiz * fx - aix * fz
    btorque[bi, 2] += aix * fy - aiy * fx
    if ROLLING:    # |T| = μ_r F_n R_i (Eq. 7), applied against ω in the kick
        broll[bi] += materials.mur[mi, mw] * fn * arm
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
def leave(b, t, fate, bodies):
    """Body b leaves the run at time t (s) with ``fate``, where it is now."""
    bodies.state[b] = REMOVED
    bodies.exit_time[b] = t
    bodies.fate[b] = fate
    bodies.exit_position[b, 0] = bodies.x[b, 0]
    bodies.exit_position[b, 1] = bodies.x[b, 1]
    bodies.exit_position[b, 2] = bodies.x[b, 2]


@inline
def move(t1, dt, gx, gy, gz, mux, muy, muz, bodies, mesh, run, abody, na):
    """Stage 1: first half kick, drift and rotation of each active body; a body outside a
    closed side of the domain is lost, one below a panel's mesh is undersize, one past the
    discharge end oversize (``classify``). Returns whether a body left."""
    h = 0.5 * dt
    bx, bv, bw, bq, bstate = bodies.x, bodies.v, bodies.w, bodies.q, bodies.state
    lo, hi, periodic = run.lo, run.hi, run.periodic
    changed = False
    for ia in range(na):
        b = abody[ia]
        if bstate[b] != ACTIVE:
            continue
        kick(b, h, gx, gy, gz, bodies)
        bx[b, 0] += dt * bv[b, 0]
        bx[b, 1] += dt * bv[b, 1]
        bx[b, 2] += dt * bv[b, 2]
        if CLUMPS:
            wx, wy, wz = midpoint_rotation(bq[b], bodies.inertia[b], bw[b, 0], bw[b, 1],
                                           bw[b, 2], dt, run.scratch)
            bw[b, 0], bw[b, 1], bw[b, 2] = wx, wy, wz
        if CLOSED:
            for k in range(3):
                if not periodic[k] and (bx[b, k] < lo[k] or bx[b, k] > hi[k]):
                    leave(b, t1, LOST, bodies)
                    changed = True
        if MESH and bstate[b] == ACTIVE:
            fate, panel = classify(bx[b, 0] - mux, bx[b, 1] - muy, bx[b, 2] - muz, bodies.bound[b],
                                   mesh.origin, mesh.tangent, mesh.normal, mesh.length,
                                   mesh.par[DISCHARGE], mesh.par[WIRE_R])
            if fate != 0:
                if math.isnan(bodies.landing[b]):
                    bodies.landing[b] = t1
                leave(b, t1, fate, bodies)
                bodies.panel[b] = panel
                changed = True
    return changed


@inline
def sphere_at(s, b, bodies, spheres):
    """Put sphere s of body b at the body's centre plus its rotated offset."""
    ox, oy, oz = rotate(bodies.q[b], spheres.offset[s, 0], spheres.offset[s, 1], spheres.offset[s, 2])
    spheres.x[s, 0] = bodies.x[b, 0] + ox
    spheres.x[s, 1] = bodies.x[b, 1] + oy
    spheres.x[s, 2] = bodies.x[b, 2] + oz


@inline
def place_spheres(bodies, spheres, asph, nsa):
    """Stage 2: spheres follow their body's state and (clumps) its position and orientation."""
    for ia in range(nsa):
        s = asph[ia]
        b = spheres.body[s]
        spheres.active[s] = bodies.state[b] == ACTIVE
        if CLUMPS and spheres.active[s]:
            sphere_at(s, b, bodies, spheres)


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
                sphere_at(s, b, bodies, spheres)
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
        for ia in range(nsa):
            s = asph[ia]
            if sactive[s]:
                dx = sx[s, 0] - sx0[s, 0]
                dy = sx[s, 1] - sx0[s, 1]
                dz = sx[s, 2] - sx0[s, 2]
                if dx * dx + dy * dy + dz * dz > half_skin2:
                    rebuild = True
                    break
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
                    sphere_at(s, spheres.body[s], bodies, spheres)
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
        bi = sbody[i]
        ri = srad[i]
        mi = smat[i]
        for p in range(pstart[i], pstart[i + 1]):
            j = pj[p]
            if not sactive[j]:
                continue
            dx = sx[i, 0] - sx[j, 0]
            dy = sx[i, 1] - sx[j, 1]
            dz = sx[i, 2] - sx[j, 2]
            if PERIODIC:
                dx = min_image(dx, length0, per0)
                dy = min_image(dy, length1, per1)
                dz = min_image(dz, length2, per2)
            rj = srad[j]
            rs = ri + rj
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rs * rs:
                if FRICTION:
                    phist[p, 0] = 0.0
                    phist[p, 1] = 0.0
                    phist[p, 2] = 0.0
                continue
            dist = math.sqrt(r2)
            if dist > 1e-9 * rs:
                nx, ny, nz = dx / dist, dy / dist, dz / dist
            else:
                nx, ny, nz = 0.0, 0.0, 1.0
            delta = rs - dist
            ratio = delta / min(ri, rj)
            if ratio > max_ratio:
                max_ratio = ratio
                if ratio > overlap_limit:
                    return OVERLAP, i, max_ratio
            bj = sbody[j]
            mj = smat[j]
            li = ri - 0.5 * delta
            lj = rj - 0.5 * delta
            aix, aiy, aiz = -li * nx, -li * ny, -li * nz
            ajx, ajy, ajz = lj * nx, lj * ny, lj * nz
            if CLUMPS:
                aix += sx[i, 0] - bx[bi, 0]
                aiy += sx[i, 1] - bx[bi, 1]
                aiz += sx[i, 2] - bx[bi, 2]
                ajx += sx[j, 0] - bx[bj, 0]
                ajy += sx[j, 1] - bx[bj, 1]
                ajz += sx[j, 2] - bx[bj, 2]
            wix, wiy, wiz = bw[bi, 0], bw[bi, 1], bw[bi, 2]
            wjx, wjy, wjz = bw[bj, 0], bw[bj, 1], bw[bj, 2]
            vx = (bv[bi, 0] + wiy * aiz - wiz * aiy) - (bv[bj, 0] + wjy * ajz - wjz * ajy)
            vy = (bv[bi, 1] + wiz * aix - wix * aiz) - (bv[bj, 1] + wjz * ajx - wjx * ajz)
            vz = (bv[bi, 2] + wix * aiy - wiy * aix) - (bv[bj, 2] + wjx * ajy - wjy * ajx)
            h0, h1, h2 = 0.0, 0.0, 0.0
            if FRICTION:
                h0, h1, h2 = phist[p, 0], phist[p, 1], phist[p, 2]
            fn, fx, fy, fz, hx, hy, hz = hertz_mindlin(
                delta, nx, ny, nz, vx, vy, vz, ri * rj / rs,
                bmass[bi] * bmass[bj] / (bmass[bi] + bmass[bj]), estar[mi, mj],
                gstar[mi, mj], damp[mi, mj], mu[mi, mj], FRICTION, h0, h1, h2, dt)
            if FRICTION:
                phist[p, 0], phist[p, 1], phist[p, 2] = hx, hy, hz
            bforce[bi, 0] += fx
            bforce[bi, 1] += fy
            bforce[bi, 2] += fz
            bforce[bj, 0] -= fx
            bforce[bj, 1] -= fy
            bforce[bj, 2] -= fz
            btorque[bi, 0] += aiy * fz - aiz * fy
            btorque[bi, 1] += aiz * fx - aix * fz
            btorque[bi, 2] += aix * fy - aiy * fx
            btorque[bj, 0] -= ajy * fz - ajz * fy
            btorque[bj, 1] -= ajz * fx - ajx * fz
            btorque[bj, 2] -= ajx * fy - ajy * fx
            if ROLLING:    # |T| = μ_r F_n R on each particle (Eq. 7), applied in the kick
                broll[bi] += mur[mi, mj] * fn * li
                broll[bj] += mur[mi, mj] * fn * lj
    return OK, -1, max_ratio


@inline
def wall_forces(t1, dt, overlap_limit, max_ratio, bodies, spheres, walls, materials, asph, nsa):
    """Stage 7: forces of the planes (moving with their vibration at time t1, s) on the
    active spheres. Returns (status, sphere, largest overlap ratio) as ``pair_forces``."""
    sx, srad, sactive, whist = spheres.x, spheres.radius, spheres.active, walls.history
    for w in range(walls.point.shape[0]):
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
        if FRICTION:    # free the history slots of wires no longer touched
            for sl in range(MAX_WIRE_CONTACTS):
                if mids[i, sl] >= 0:
                    touched = False
                    for c in range(nc):
                        if cid[c] == mids[i, sl]:
                            touched = True
                    if not touched:
                        mids[i, sl] = -1
                        mhist[i, sl, 0] = 0.0
                        mhist[i, sl, 1] = 0.0
                        mhist[i, sl, 2] = 0.0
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
                for sl in range(MAX_WIRE_CONTACTS):
                    if mids[i, sl] == cid[c]:
                        slot = sl
                if slot < 0:
                    for sl in range(MAX_WIRE_CONTACTS):
                        if mids[i, sl] < 0:
                            slot = sl
                            mids[i, sl] = cid[c]
                            break
                h0, h1, h2 = mhist[i, slot, 0], mhist[i, slot, 1], mhist[i, slot, 2]
            hx, hy, hz = flat_contact(i, cgeo[c, 0], cgeo[c, 1], cgeo[c, 2], delta, cgeo[c, 4],
                                      mvx, mvy, mvz, mesh.material, h0, h1, h2, dt, bodies, spheres,
                                      materials)
            if FRICTION:
                mhist[i, slot, 0], mhist[i, slot, 1], mhist[i, slot, 2] = hx, hy, hz
    return OK, -1, max_ratio


@inline
def final_kick(dt, gx, gy, gz, bodies, abody, na):
    """Stage 9: second half kick of the active bodies. Returns (NAN, body) for the first body
    whose velocity or angular velocity is no longer finite, else (OK, −1)."""
    bv, bw = bodies.v, bodies.w
    for ia in range(na):
        b = abody[ia]
        if bodies.state[b] != ACTIVE:
            continue
        kick(b, 0.5 * dt, gx, gy, gz, bodies)
        if not (math.isfinite(bv[b, 0]) and math.isfinite(bv[b, 1]) and math.isfinite(bv[b, 2])
                and math.isfinite(bw[b, 0]) and math.isfinite(bw[b, 1]) and math.isfinite(bw[b, 2])):
            return NAN, b
    return OK, -1


@kernel
def advance(nsteps, t0, dt, resume, skin, overlap_limit, bodies, spheres, pairs, walls, mesh,
            materials, run):
    """Advance ``nsteps`` steps of ``dt`` (s) from time ``t0`` (s); the records are those of
    ``dem.kernels.records``. Returns (status, index, steps done, largest overlap ratio); on
    OVERFLOW ``index`` is the pair capacity needed and the call must be repeated with
    ``resume=True`` (the interrupted step goes on at its neighbour list)."""
    gx, gy, gz = run.gravity[0], run.gravity[1], run.gravity[2]
    max_ratio = 0.0
    mux = muy = muz = mvx = mvy = mvz = 0.0
    abody = np.empty(bodies.state.shape[0], np.int64)
    asph = np.empty(spheres.active.shape[0], np.int64)
    na, nsa = active_lists(bodies, spheres, abody, asph)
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
            status, needed = neighbour_list(skin, bodies, spheres, pairs, run, asph, nsa)
            if status != OK:
                return status, needed, step, max_ratio
        clear_forces(bodies, abody, na)
        if PAIRS:
            status, index, max_ratio = pair_forces(dt, overlap_limit, max_ratio, bodies, spheres, pairs,
                                                   materials, run, asph, nsa)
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
        status, index = final_kick(dt, gx, gy, gz, bodies, abody, na)
        if status != OK:
            return status, index, step, max_ratio
    return OK, -1, nsteps, max_ratio
