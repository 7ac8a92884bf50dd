"""The step, in stages, assembled from the effects a scene calls for.

This module is a template: ``dem.kernels.assemble`` writes a copy of it in which each effect
switch below is a frozen constant, so that the code of a switched-off effect is compiled
away (no neighbour grid without particle–particle contacts, no history without friction, no
orientation without clumps), and numba caches that copy's compiled code on disk.

Velocity Verlet: half kick, drift, forces at the new positions, half kick; the normal damping
of each contact is implicit in the end-of-step normal velocity. Every ``prange`` loop writes
only its own rows (a body, a sphere, a pair's slot) and every sum is taken in a fixed order
(a body gathers its pairs in ascending pair order, then its walls, then its wires), so results
are bit-identical for any number of threads. The records are ``dem.kernels.records``.
"""
import math

from numba import prange

from dem.kernels.contact import hertz_mindlin
from dem.kernels.jit import inline, kernel, parallel_kernel
from dem.kernels.mesh import DISCHARGE_X, MAX_WIRE_CONTACTS, WIRE_R, classify, wire_contacts
from dem.kernels.neighbours import build_pairs, min_image
from dem.kernels.records import (ACTIVE, BLOCKED, F, FED, NAN, OK, OVERFLOW, OVERLAP, PAIR_COUNT,
                                 RATIO, REBUILD, REBUILDS, REMOVED, ROLL_I, ROLL_J, TI, TJ)
from dem.kernels.rigid import inverse_inertia_apply, midpoint_rotation, rotate

# ---- effects: each specialised copy of this module sets these (dem.kernels.assemble)
PAIRS = WALLS = FRICTION = ROLLING = CLUMPS = MOVING = PERIODIC = CLOSED = FEED = MESH = True
# ---- end of effects


@inline
def kick(b, h, gx, gy, gz, v, w, q, mass, inertia, force, torque, roll):
    """Half kick (h = dt/2, s) of body b. Rolling friction (capacity roll[b] = Σ μ_r F_n R,
    N m) opposes the resulting spin and may stop it, never reverse it; below the capacity ω
    stays 0."""
    inv_m = 1.0 / mass[b]
    v[b, 0] += h * (force[b, 0] * inv_m + gx)
    v[b, 1] += h * (force[b, 1] * inv_m + gy)
    v[b, 2] += h * (force[b, 2] * inv_m + gz)
    if CLUMPS:
        dwx, dwy, dwz = inverse_inertia_apply(q[b], inertia[b], h * torque[b, 0],
                                              h * torque[b, 1], h * torque[b, 2])
    else:
        k = h / inertia[b, 0]
        dwx, dwy, dwz = k * torque[b, 0], k * torque[b, 1], k * torque[b, 2]
    wx, wy, wz = w[b, 0] + dwx, w[b, 1] + dwy, w[b, 2] + dwz
    if ROLLING and roll[b] > 0.0:
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        if wn > 0.0:
            m = h * roll[b] / wn          # torque impulse per unit ω, along −ω̂
            if CLUMPS:
                ex, ey, ez = inverse_inertia_apply(q[b], inertia[b], -m * wx, -m * wy, -m * wz)
            else:
                k = m / inertia[b, 0]
                ex, ey, ez = -k * wx, -k * wy, -k * wz
            dc = (ex * wx + ey * wy + ez * wz) / wn
            if wn + dc <= 0.0:
                wx, wy, wz = 0.0, 0.0, 0.0
            else:
                wx, wy, wz = wx + ex, wy + ey, wz + ez
    w[b, 0], w[b, 1], w[b, 2] = wx, wy, wz


@inline
def flat_contact(i, b, nx, ny, nz, delta, arm, uvx, uvy, uvz, mw, h0, h1, h2, dt,
                 x, v, w, mass, force, torque, roll, smat, sx, estar, gstar, damp, mu, mur):
    """Sphere i of body b on a flat surface (plane or wire: R* = R_i, m* = body mass) of
    material mw moving at (uvx, uvy, uvz) m/s; unit normal n towards the sphere, ``arm`` =
    distance (m) from the sphere's centre to the contact point. Adds force and torques to
    body b and returns the new tangential spring (zeros without friction)."""
    mi = smat[i]
    ri_ = arm + delta
    aix, aiy, aiz = -arm * nx, -arm * ny, -arm * nz
    if CLUMPS:
        aix += sx[i, 0] - x[b, 0]
        aiy += sx[i, 1] - x[b, 1]
        aiz += sx[i, 2] - x[b, 2]
    wix, wiy, wiz = w[b, 0], w[b, 1], w[b, 2]
    vx = v[b, 0] + wiy * aiz - wiz * aiy - uvx
    vy = v[b, 1] + wiz * aix - wix * aiz - uvy
    vz = v[b, 2] + wix * aiy - wiy * aix - uvz
    fn, fx, fy, fz, hx, hy, hz = hertz_mindlin(
        delta, nx, ny, nz, vx, vy, vz, ri_, mass[b], estar[mi, mw], gstar[mi, mw],
        damp[mi, mw], mu[mi, mw], FRICTION, h0, h1, h2, dt)
    force[b, 0] += fx
    force[b, 1] += fy
    force[b, 2] += fz
    torque[b, 0] += aiy * fz - aiz * fy
    torque[b, 1] += aiz * fx - aix * fz
    torque[b, 2] += aix * fy - aiy * fx
    if ROLLING:    # |T| = μ_r F_n R_i (Eq. 7), applied against ω in the kick
        roll[b] += mur[mi, mw] * fn * arm
    return hx, hy, hz


@parallel_kernel
def drift(t1, dt, gravity, bodies, domain, mesh, mux, muy, muz):
    """First half kick and drift of every active body to time t1 (s) (``drift_body``)."""
    for b in prange(bodies.x.shape[0]):
        drift_body(b, t1, dt, gravity, bodies, domain, mesh, mux, muy, muz)


@kernel
def drift_body(b, t1, dt, gravity, bodies, domain, mesh, mux, muy, muz):
    """First half kick and drift of body b, if active, to time t1 (s); clumps turn by the
    midpoint rule. Then a body that left a closed side of the domain, or became a product
    of the screen (undersize, oversize, in the screen's frame displaced by (mux, muy, muz)
    m), is removed with its exit time and position."""
    x, v, w, q, state = bodies.x, bodies.v, bodies.w, bodies.q, bodies.state
    if state[b] != ACTIVE:
        return
    kick(b, 0.5 * dt, gravity[0], gravity[1], gravity[2], v, w, q, bodies.mass, bodies.inertia,
         bodies.force, bodies.torque, bodies.roll)
    x[b, 0] += dt * v[b, 0]
    x[b, 1] += dt * v[b, 1]
    x[b, 2] += dt * v[b, 2]
    if CLUMPS:
        wx, wy, wz = midpoint_rotation(q[b], bodies.inertia[b], w[b, 0], w[b, 1], w[b, 2], dt)
        w[b, 0], w[b, 1], w[b, 2] = wx, wy, wz
    if CLOSED:
        lo, hi, periodic = domain.lo, domain.hi, domain.periodic
        for k in range(3):
            if not periodic[k] and (x[b, k] < lo[k] or x[b, k] > hi[k]):
                state[b] = REMOVED
                bodies.exit_t[b] = t1
                bodies.fate[b] = 3
                bodies.exit_x[b, 0], bodies.exit_x[b, 1], bodies.exit_x[b, 2] = x[b, 0], x[b, 1], x[b, 2]
    if MESH and state[b] == ACTIVE:
        f, k = classify(x[b, 0] - mux, x[b, 1] - muy, x[b, 2] - muz, bodies.bound[b],
                        mesh.origin, mesh.tangent, mesh.normal, mesh.length,
                        mesh.params[DISCHARGE_X], mesh.params[WIRE_R])
        if f != 0:
            if math.isnan(bodies.land_t[b]):
                bodies.land_t[b] = t1
            state[b] = REMOVED
            bodies.fate[b] = f
            bodies.panel[b] = k
            bodies.exit_t[b] = t1
            bodies.exit_x[b, 0], bodies.exit_x[b, 1], bodies.exit_x[b, 2] = x[b, 0], x[b, 1], x[b, 2]


@parallel_kernel
def place_spheres(bodies, spheres):
    """Each sphere takes its body's state and, for clumps, its world position."""
    x, q, state = bodies.x, bodies.q, bodies.state
    sbody, soff, sx, sactive = spheres.body, spheres.offset, spheres.x, spheres.active
    for s in prange(sx.shape[0]):
        b = sbody[s]
        sactive[s] = state[b] == ACTIVE
        if CLUMPS and sactive[s]:
            ox, oy, oz = rotate(q[b], soff[s, 0], soff[s, 1], soff[s, 2])
            sx[s, 0] = x[b, 0] + ox
            sx[s, 1] = x[b, 1] + oy
            sx[s, 2] = x[b, 2] + oz


@kernel
def release(t1, step, bodies, spheres, domain, feed_order, counters):
    """Release the waiting bodies due by t1 (s), in ``feed_order``, each where it overlaps no
    active sphere; a blocked release is retried every 16 steps and holds the ones behind it."""
    x, q, state, release_t, first = bodies.x, bodies.q, bodies.state, bodies.release, bodies.first_sphere
    soff, srad, sx, sactive = spheres.offset, spheres.radius, spheres.x, spheres.active
    lo, hi, periodic = domain.lo, domain.hi, domain.periodic
    ns = sx.shape[0]
    while counters[FED] < feed_order.shape[0]:
        b = feed_order[counters[FED]]
        if release_t[b] > t1 or (counters[BLOCKED] > 0 and step % 16 != 0):
            break
        free = True
        for s in range(first[b], first[b + 1]):
            if CLUMPS:
                ox, oy, oz = rotate(q[b], soff[s, 0], soff[s, 1], soff[s, 2])
                sx[s, 0] = x[b, 0] + ox
                sx[s, 1] = x[b, 1] + oy
                sx[s, 2] = x[b, 2] + oz
            for o in range(ns):
                if not sactive[o]:
                    continue
                dx = min_image(sx[s, 0] - sx[o, 0], hi[0] - lo[0], periodic[0])
                dy = min_image(sx[s, 1] - sx[o, 1], hi[1] - lo[1], periodic[1])
                dz = min_image(sx[s, 2] - sx[o, 2], hi[2] - lo[2], periodic[2])
                reach = srad[s] + srad[o]
                if dx * dx + dy * dy + dz * dz < reach * reach:
                    free = False
                    break
            if not free:
                break
        if not free:
            counters[BLOCKED] = 1
            break
        counters[BLOCKED] = 0
        state[b] = ACTIVE
        for s in range(first[b], first[b + 1]):
            sactive[s] = True
        counters[FED] += 1
        counters[REBUILD] = 1


@parallel_kernel
def needs_rebuild(spheres, skin, counters):
    """True when the list must be rebuilt: a release, or a sphere moved by more than half
    the ``skin`` (m) since the last build."""
    if counters[REBUILD] != 0:
        return True
    sx, sx0, sactive = spheres.x, spheres.x0, spheres.active
    half_skin2 = 0.25 * skin * skin
    moved = 0
    for s in prange(sx.shape[0]):
        if sactive[s]:
            dx = sx[s, 0] - sx0[s, 0]
            dy = sx[s, 1] - sx0[s, 1]
            dz = sx[s, 2] - sx0[s, 2]
            if dx * dx + dy * dy + dz * dz > half_skin2:
                moved += 1
    return moved > 0


@kernel
def rebuild_pairs(bodies, spheres, pairs, domain, skin, counters):
    """Wrap the bodies into the periodic box, build the pair list anew (histories carried
    over) with each pair's image shift, and index each body's pairs in ascending order.
    Returns the pair count, which exceeds the capacity when the arrays must grow."""
    x, q, state = bodies.x, bodies.q, bodies.state
    sbody, soff, srad, sx, sx0, sactive = (spheres.body, spheres.offset, spheres.radius, spheres.x,
                                           spheres.x0, spheres.active)
    lo, hi, periodic = domain.lo, domain.hi, domain.periodic
    nb, ns = x.shape[0], sx.shape[0]
    if PERIODIC:
        for b in range(nb):
            if state[b] == ACTIVE:
                for k in range(3):
                    if periodic[k]:
                        x[b, k] -= (hi[k] - lo[k]) * math.floor((x[b, k] - lo[k]) / (hi[k] - lo[k]))
        if CLUMPS:
            for s in range(ns):
                if sactive[s]:
                    b = sbody[s]
                    ox, oy, oz = rotate(q[b], soff[s, 0], soff[s, 1], soff[s, 2])
                    sx[s, 0] = x[b, 0] + ox
                    sx[s, 1] = x[b, 1] + oy
                    sx[s, 2] = x[b, 2] + oz
    glo = lo.copy()
    ghi = hi.copy()
    if not (PERIODIC or CLOSED):
        for k in range(3):
            glo[k], ghi[k] = math.inf, -math.inf
        for s in range(ns):
            if sactive[s]:
                for k in range(3):
                    glo[k] = min(glo[k], sx[s, k])
                    ghi[k] = max(ghi[k], sx[s, k])
        for k in range(3):
            ghi[k] = max(ghi[k], glo[k] + 1e-12)
    count = build_pairs(sx, srad, sbody, sactive, glo, ghi, periodic, skin, CLUMPS, FRICTION,
                        pairs.start, pairs.j, pairs.hist, pairs.new_start, pairs.new_j,
                        pairs.new_hist, pairs.new_shift)
    if count > pairs.j.shape[0]:
        return count
    pairs.start[:] = pairs.new_start
    pairs.j[:count] = pairs.new_j[:count]
    pairs.shift[:count] = pairs.new_shift[:count]
    if FRICTION:
        pairs.hist[:count] = pairs.new_hist[:count]
    index_body_pairs(sbody, pairs.start, pairs.j, nb, pairs.body_start, pairs.body_pair)
    counters[PAIR_COUNT] = count
    counters[REBUILD] = 0
    counters[REBUILDS] += 1
    for s in range(ns):
        sx0[s, 0], sx0[s, 1], sx0[s, 2] = sx[s, 0], sx[s, 1], sx[s, 2]
    return count


@kernel
def index_body_pairs(sbody, start, pj, nb, body_start, body_pair):
    """CSR by body of the pairs touching it, in ascending pair order: entry 2 p for pair p
    whose sphere i belongs to the body, 2 p + 1 for its sphere j (a counting sort)."""
    ns = start.shape[0] - 1
    body_start[:] = 0
    for i in range(ns):
        for p in range(start[i], start[i + 1]):
            body_start[sbody[i] + 1] += 1
            body_start[sbody[pj[p]] + 1] += 1
    for b in range(nb):
        body_start[b + 1] += body_start[b]
    fill = body_start[:nb].copy()
    for i in range(ns):
        for p in range(start[i], start[i + 1]):
            bi, bj = sbody[i], sbody[pj[p]]
            body_pair[fill[bi]] = 2 * p
            fill[bi] += 1
            body_pair[fill[bj]] = 2 * p + 1
            fill[bj] += 1


@parallel_kernel
def pair_forces(dt, bodies, spheres, pairs, mat, domain):
    """Hertz–Mindlin force of every listed pair (``sphere_pairs``, sphere by sphere). Returns
    the largest overlap ratio."""
    max_ratio = 0.0
    for i in prange(spheres.x.shape[0]):
        max_ratio = max(max_ratio, sphere_pairs(i, dt, bodies, spheres, pairs, mat, domain))
    return max_ratio


@kernel
def sphere_pairs(i, dt, bodies, spheres, pairs, mat, domain):
    """The force of each listed pair (i, j) in contact into the pair's own slot (force and
    torques on i, torque on j, rolling-torque capacities, overlap ratio), its spring updated;
    pairs out of contact have their spring reset and ``touch`` 0. Returns the largest
    overlap ratio."""
    x, v, w, mass = bodies.x, bodies.v, bodies.w, bodies.mass
    sbody, srad, smat, sx, sactive = spheres.body, spheres.radius, spheres.material, spheres.x, spheres.active
    start, pj, phist, pshift, slot, touch = pairs.start, pairs.j, pairs.hist, pairs.shift, pairs.slot, pairs.touch
    estar, gstar, damp, mu, mur = mat.estar, mat.gstar, mat.damp, mat.mu, mat.mur
    length0, length1, length2 = domain.hi[0] - domain.lo[0], domain.hi[1] - domain.lo[1], domain.hi[2] - domain.lo[2]
    per0, per1, per2 = domain.periodic[0], domain.periodic[1], domain.periodic[2]
    max_ratio = 0.0
    if not sactive[i]:
        for p in range(start[i], start[i + 1]):
            touch[p] = 0
        return max_ratio
    bi = sbody[i]
    ri = srad[i]
    mi = smat[i]
    for p in range(start[i], start[i + 1]):
        touch[p] = 0
        j = pj[p]
        if not sactive[j]:
            continue
        dx = sx[i, 0] - sx[j, 0]
        dy = sx[i, 1] - sx[j, 1]
        dz = sx[i, 2] - sx[j, 2]
        if PERIODIC:    # the image of the list build, unless the pair has moved half a box
            ex, ey, ez = dx - pshift[p, 0], dy - pshift[p, 1], dz - pshift[p, 2]
            dx = ex if abs(ex) <= 0.5 * length0 else min_image(dx, length0, per0)
            dy = ey if abs(ey) <= 0.5 * length1 else min_image(dy, length1, per1)
            dz = ez if abs(ez) <= 0.5 * length2 else min_image(dz, length2, per2)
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
        max_ratio = max(max_ratio, ratio)
        bj = sbody[j]
        mj = smat[j]
        li = ri - 0.5 * delta
        lj = rj - 0.5 * delta
        aix, aiy, aiz = -li * nx, -li * ny, -li * nz
        ajx, ajy, ajz = lj * nx, lj * ny, lj * nz
        if CLUMPS:
            aix += sx[i, 0] - x[bi, 0]
            aiy += sx[i, 1] - x[bi, 1]
            aiz += sx[i, 2] - x[bi, 2]
            ajx += sx[j, 0] - x[bj, 0]
            ajy += sx[j, 1] - x[bj, 1]
            ajz += sx[j, 2] - x[bj, 2]
        wix, wiy, wiz = w[bi, 0], w[bi, 1], w[bi, 2]
        wjx, wjy, wjz = w[bj, 0], w[bj, 1], w[bj, 2]
        vx = (v[bi, 0] + wiy * aiz - wiz * aiy) - (v[bj, 0] + wjy * ajz - wjz * ajy)
        vy = (v[bi, 1] + wiz * aix - wix * aiz) - (v[bj, 1] + wjz * ajx - wjx * ajz)
        vz = (v[bi, 2] + wix * aiy - wiy * aix) - (v[bj, 2] + wjx * ajy - wjy * ajx)
        h0, h1, h2 = 0.0, 0.0, 0.0
        if FRICTION:
            h0, h1, h2 = phist[p, 0], phist[p, 1], phist[p, 2]
        fn, fx, fy, fz, hx, hy, hz = hertz_mindlin(
            delta, nx, ny, nz, vx, vy, vz, ri * rj / rs,
            mass[bi] * mass[bj] / (mass[bi] + mass[bj]), estar[mi, mj],
            gstar[mi, mj], damp[mi, mj], mu[mi, mj], FRICTION, h0, h1, h2, dt)
        if FRICTION:
            phist[p, 0], phist[p, 1], phist[p, 2] = hx, hy, hz
        touch[p] = 1
        slot[p, F], slot[p, F + 1], slot[p, F + 2] = fx, fy, fz
        slot[p, TI] = aiy * fz - aiz * fy
        slot[p, TI + 1] = aiz * fx - aix * fz
        slot[p, TI + 2] = aix * fy - aiy * fx
        slot[p, TJ] = ajy * fz - ajz * fy
        slot[p, TJ + 1] = ajz * fx - ajx * fz
        slot[p, TJ + 2] = ajx * fy - ajy * fx
        if ROLLING:    # |T| = μ_r F_n R on each particle (Eq. 7), applied in the kick
            slot[p, ROLL_I] = mur[mi, mj] * fn * li
            slot[p, ROLL_J] = mur[mi, mj] * fn * lj
        slot[p, RATIO] = ratio
    return max_ratio


@inline
def gather_pairs(b, force, torque, roll, slot, touch, body_start, body_pair):
    """Add to body b the forces of its pairs in contact, in ascending pair order."""
    for e in range(body_start[b], body_start[b + 1]):
        p = body_pair[e] >> 1
        if touch[p] == 0:
            continue
        if body_pair[e] & 1 == 0:
            force[b, 0] += slot[p, F]
            force[b, 1] += slot[p, F + 1]
            force[b, 2] += slot[p, F + 2]
            torque[b, 0] += slot[p, TI]
            torque[b, 1] += slot[p, TI + 1]
            torque[b, 2] += slot[p, TI + 2]
            if ROLLING:
                roll[b] += slot[p, ROLL_I]
        else:
            force[b, 0] -= slot[p, F]
            force[b, 1] -= slot[p, F + 1]
            force[b, 2] -= slot[p, F + 2]
            torque[b, 0] -= slot[p, TJ]
            torque[b, 1] -= slot[p, TJ + 1]
            torque[b, 2] -= slot[p, TJ + 2]
            if ROLLING:
                roll[b] += slot[p, ROLL_J]


@parallel_kernel
def body_forces_and_kick(t1, dt, gravity, overlap_limit, bodies, spheres, pairs, walls, mesh, mat,
                         mux, muy, muz, mvx, mvy, mvz):
    """Forces and second half kick of every active body (``body_forces``). Returns (largest
    overlap ratio of wall and wire contacts, bodies whose overlap broke ``overlap_limit``
    (``bodies.fail`` names the sphere), bodies whose velocity is no longer finite)."""
    max_ratio = 0.0
    broken = 0
    not_finite = 0
    for b in prange(bodies.x.shape[0]):
        ratio, bad, nan = body_forces(b, t1, dt, gravity, overlap_limit, bodies, spheres, pairs, walls,
                                      mesh, mat, mux, muy, muz, mvx, mvy, mvz)
        max_ratio = max(max_ratio, ratio)
        broken += bad
        not_finite += nan
    return max_ratio, broken, not_finite


@kernel
def body_forces(b, t1, dt, gravity, overlap_limit, bodies, spheres, pairs, walls, mesh, mat,
                mux, muy, muz, mvx, mvy, mvz):
    """Body b, if active, sums its forces in a fixed order — its pairs (ascending), the walls
    (wall by wall, sphere by sphere), the screen's wires (sphere by sphere) — and takes its
    second half kick. The screen is displaced by (mux, muy, muz) m and moves at (mvx, mvy,
    mvz) m/s. Returns (largest overlap ratio of its wall and wire contacts, 1 if one broke
    ``overlap_limit`` (``bodies.fail[b]`` names the sphere), 1 if its velocity is no longer
    finite)."""
    x, v, w, q, state = bodies.x, bodies.v, bodies.w, bodies.q, bodies.state
    mass, inertia, force, torque, roll = bodies.mass, bodies.inertia, bodies.force, bodies.torque, bodies.roll
    first, land_t, fail = bodies.first_sphere, bodies.land_t, bodies.fail
    srad, smat, sx = spheres.radius, spheres.material, spheres.x
    slot, touch, body_start, body_pair = pairs.slot, pairs.touch, pairs.body_start, pairs.body_pair
    wpoint, wnormal, wmat, wamp, womega, whist = (walls.point, walls.normal, walls.material, walls.amplitude,
                                                  walls.omega, walls.hist)
    org, tan, nrm, length, mpar, mmat, mids, mhist, cids, cgeos = (
        mesh.origin, mesh.tangent, mesh.normal, mesh.length, mesh.params, mesh.material, mesh.ids, mesh.hist,
        mesh.contact_id, mesh.contact_geo)
    estar, gstar, damp, mu, mur = mat.estar, mat.gstar, mat.damp, mat.mu, mat.mur
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    h = 0.5 * dt
    max_ratio = 0.0
    broken = 0
    not_finite = 0
    if state[b] != ACTIVE:
        return max_ratio, broken, not_finite
    fail[b] = -1
    for k in range(3):
        force[b, k] = 0.0
        torque[b, k] = 0.0
    if ROLLING:
        roll[b] = 0.0
    if PAIRS:
        gather_pairs(b, force, torque, roll, slot, touch, body_start, body_pair)
    if WALLS:
        for wl in range(wpoint.shape[0]):
            px, py, pz = wpoint[wl, 0], wpoint[wl, 1], wpoint[wl, 2]
            uvx, uvy, uvz = 0.0, 0.0, 0.0
            if MOVING:
                sn = math.sin(womega[wl] * t1)
                cs = womega[wl] * math.cos(womega[wl] * t1)
                px += wamp[wl, 0] * sn
                py += wamp[wl, 1] * sn
                pz += wamp[wl, 2] * sn
                uvx, uvy, uvz = wamp[wl, 0] * cs, wamp[wl, 1] * cs, wamp[wl, 2] * cs
            nx, ny, nz = wnormal[wl, 0], wnormal[wl, 1], wnormal[wl, 2]
            for i in range(first[b], first[b + 1]):
                ri = srad[i]
                d = (sx[i, 0] - px) * nx + (sx[i, 1] - py) * ny + (sx[i, 2] - pz) * nz
                if d >= ri or d <= -ri:
                    if FRICTION:
                        whist[i, wl, 0] = 0.0
                        whist[i, wl, 1] = 0.0
                        whist[i, wl, 2] = 0.0
                    continue
                delta = ri - d
                ratio = delta / ri
                max_ratio = max(max_ratio, ratio)
                if ratio > overlap_limit and fail[b] < 0:
                    fail[b] = i
                h0, h1, h2 = 0.0, 0.0, 0.0
                if FRICTION:
                    h0, h1, h2 = whist[i, wl, 0], whist[i, wl, 1], whist[i, wl, 2]
                hx, hy, hz = flat_contact(i, b, nx, ny, nz, delta, d, uvx, uvy, uvz, wmat[wl],
                                          h0, h1, h2, dt, x, v, w, mass, force, torque, roll, smat, sx,
                                          estar, gstar, damp, mu, mur)
                if FRICTION:
                    whist[i, wl, 0], whist[i, wl, 1], whist[i, wl, 2] = hx, hy, hz
    if MESH:
        for i in range(first[b], first[b + 1]):
            ratio = wire_forces(i, b, dt, mux, muy, muz, mvx, mvy, mvz, t1, cids[i], cgeos[i], mids, mhist,
                                org, tan, nrm, length, mpar, mmat, x, v, w, mass, force, torque, roll,
                                land_t, srad, smat, sx, estar, gstar, damp, mu, mur)
            max_ratio = max(max_ratio, ratio)
            if ratio > overlap_limit and fail[b] < 0:
                fail[b] = i
    if fail[b] >= 0:
        broken += 1
    kick(b, h, gx, gy, gz, v, w, q, mass, inertia, force, torque, roll)
    if not (math.isfinite(v[b, 0]) and math.isfinite(v[b, 1]) and math.isfinite(v[b, 2])
            and math.isfinite(w[b, 0]) and math.isfinite(w[b, 1]) and math.isfinite(w[b, 2])):
        not_finite += 1
    return max_ratio, broken, not_finite


@kernel
def wire_forces(i, b, dt, mux, muy, muz, mvx, mvy, mvz, t1, cid, cgeo, mids, mhist, org, tan, nrm, length,
                mpar, mmat, x, v, w, mass, force, torque, roll, land_t, srad, smat, sx, estar, gstar, damp, mu, mur):
    """The screen's wires (panels org, tan, nrm, length; parameters mpar; material mmat) on
    sphere i of body b, using its contact buffers cid, cgeo, with their springs kept per wire
    in mids, mhist; the first contact sets the body's landing time. Returns the largest
    overlap ratio."""
    nc = wire_contacts(sx[i, 0] - mux, sx[i, 1] - muy, sx[i, 2] - muz, srad[i],
                       org, tan, nrm, length, mpar, cid, cgeo)
    if nc > 0 and math.isnan(land_t[b]):
        land_t[b] = t1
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
    max_ratio = 0.0
    for c in range(nc):
        delta = cgeo[c, 3]
        max_ratio = max(max_ratio, delta / srad[i])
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
        hx, hy, hz = flat_contact(i, b, cgeo[c, 0], cgeo[c, 1], cgeo[c, 2], delta, cgeo[c, 4], mvx, mvy, mvz,
                                  mmat, h0, h1, h2, dt, x, v, w, mass, force, torque, roll, smat, sx,
                                  estar, gstar, damp, mu, mur)
        if FRICTION:
            mhist[i, slot, 0], mhist[i, slot, 1], mhist[i, slot, 2] = hx, hy, hz
    return max_ratio


@kernel
def first_overlap(pairs, count, overlap_limit):
    """The sphere i of the first listed pair in contact whose overlap ratio broke the limit, or −1."""
    for i in range(pairs.start.shape[0] - 1):
        for p in range(pairs.start[i], pairs.start[i + 1]):
            if p < count and pairs.touch[p] and pairs.slot[p, RATIO] > overlap_limit:
                return i
    return -1


@kernel
def first_flagged(bodies, broken):
    """The first body with a broken overlap (its sphere) or, with ``broken`` False, the first
    active body whose velocity is not finite."""
    for b in range(bodies.x.shape[0]):
        if bodies.state[b] != ACTIVE:
            continue
        if broken and bodies.fail[b] >= 0:
            return bodies.fail[b]
        if not broken:
            for k in range(3):
                if not (math.isfinite(bodies.v[b, k]) and math.isfinite(bodies.w[b, k])):
                    return b
    return -1


@kernel
def advance(nsteps, t0, dt, resume, gravity, skin, overlap_limit, bodies, spheres, pairs, walls,
            mesh, mat, domain, feed_order, counters):
    """Advance ``nsteps`` steps of ``dt`` (s) from time ``t0`` (s).

    Returns (status, index, steps done, largest overlap ratio): OVERLAP names the sphere, NAN
    the body; on OVERFLOW ``index`` is the pair capacity needed and the call must be repeated
    with ``resume=True`` (the interrupted step starts again at its neighbour list)."""
    max_ratio = 0.0
    mux = muy = muz = mvx = mvy = mvz = 0.0
    for step in range(nsteps):
        t1 = t0 + (step + 1) * dt
        if MESH:
            om = mesh.motion[3]
            msn = math.sin(om * t1)
            mcs = om * math.cos(om * t1)
            mux, muy, muz = mesh.motion[0] * msn, mesh.motion[1] * msn, mesh.motion[2] * msn
            mvx, mvy, mvz = mesh.motion[0] * mcs, mesh.motion[1] * mcs, mesh.motion[2] * mcs
        if not (resume and step == 0):
            drift(t1, dt, gravity, bodies, domain, mesh, mux, muy, muz)
            if CLUMPS or CLOSED or MESH:
                place_spheres(bodies, spheres)
            if FEED:
                release(t1, step, bodies, spheres, domain, feed_order, counters)
        if PAIRS:
            if needs_rebuild(spheres, skin, counters):
                count = rebuild_pairs(bodies, spheres, pairs, domain, skin, counters)
                if count > pairs.j.shape[0]:
                    return OVERFLOW, count, step, max_ratio
            max_ratio = max(max_ratio, pair_forces(dt, bodies, spheres, pairs, mat, domain))
            if max_ratio > overlap_limit:
                return OVERLAP, first_overlap(pairs, counters[PAIR_COUNT], overlap_limit), step, max_ratio
        ratio, broken, not_finite = body_forces_and_kick(t1, dt, gravity, overlap_limit, bodies, spheres,
                                                         pairs, walls, mesh, mat, mux, muy, muz, mvx, mvy, mvz)
        max_ratio = max(max_ratio, ratio)
        if broken > 0:
            return OVERLAP, first_flagged(bodies, True), step, max_ratio
        if not_finite > 0:
            return NAN, first_flagged(bodies, False), step, max_ratio
    return OK, -1, nsteps, max_ratio
