"""The step, written once for every effect; ``dem.kernels.compiled`` makes one copy of this
module per set of effects with the switches below frozen, so the code of a switched-off
effect is compiled away (no neighbour grid without particle–particle contacts, no history
without friction, no orientation without clumps), and numba caches each copy's machine code
on disk. Continuous parameters stay arguments. Velocity Verlet: half kick, drift, forces at
the new positions, half kick; the normal damping of each contact is implicit in the
end-of-step normal velocity, which keeps the restitution of short, strongly damped contacts
accurate. Imports are absolute, so that a copy outside the package imports the same kernels.
"""
import math

import numpy as np

from dem.kernels.contact import hertz_mindlin
from dem.kernels.jit import inline, kernel
from dem.kernels.mesh import MAX_WIRE_CONTACTS, WIRE_R, classify, wire_contacts
from dem.kernels.neighbours import build_pairs, min_image
from dem.kernels.rigid import inverse_inertia_apply, midpoint_rotation, rotate

OK, NAN, OVERLAP, OVERFLOW = 0, 1, 2, 3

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
def active_lists(bstate, sactive, abody, asph):
    """Write the active bodies and spheres, ascending, to abody and asph; return their counts."""
    na = 0
    for b in range(bstate.shape[0]):
        if bstate[b] == 1:
            abody[na] = b
            na += 1
    nsa = 0
    for s in range(sactive.shape[0]):
        if sactive[s]:
            asph[nsa] = s
            nsa += 1
    return na, nsa


@inline
def kick(b, h, gx, gy, gz, bv, bw, bq, bmass, binertia, bforce, btorque, broll):
    """Half kick of body b. Rolling friction (capacity broll[b] = Σ μ_r F_n R, N m) opposes
    the resulting spin and may stop it, never reverse it; below the capacity ω stays 0."""
    inv_m = 1.0 / bmass[b]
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
def flat_contact(i, nx, ny, nz, delta, arm, uvx, uvy, uvz, mw, h0, h1, h2, dt,
                 bx, bv, bw, bmass, bforce, btorque, broll,
                 sbody, smat, sx, estar, gstar, damp, mu, mur):
    """Sphere i on a flat surface (plane or wire: R* = R_i, m* = body mass) of material mw
    moving at (uvx, uvy, uvz) m/s; unit normal n towards the sphere, ``arm`` = distance (m)
    from the sphere's centre to the contact point. Adds force and torques to the body and
    returns the new tangential spring (zeros without friction)."""
    bi = sbody[i]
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
        delta, nx, ny, nz, vx, vy, vz, ri_, bmass[bi], estar[mi, mw], gstar[mi, mw],
        damp[mi, mw], mu[mi, mw], FRICTION, h0, h1, h2, dt)
    bforce[bi, 0] += fx
    bforce[bi, 1] += fy
    bforce[bi, 2] += fz
    btorque[bi, 0] += aiy * fz - aiz * fy
    btorque[bi, 1] += aiz * fx - aix * fz
    btorque[bi, 2] += aix * fy - aiy * fx
    if ROLLING:    # |T| = μ_r F_n R_i (Eq. 7), applied against ω in the kick
        broll[bi] += mur[mi, mw] * fn * arm
    return hx, hy, hz

@kernel
def advance(nsteps, t0, dt, resume, gravity, skin, overlap_limit,
            bx, bv, bw, bq, bmass, binertia, bstate, brelease, bexit_t, bforce, btorque, broll,
            sbody, bsph, soff, srad, smat, sx, sx0, sactive,
            pstart, pj, phist, nstart, nj, nhist,
            wp0, wn, wmat, wamp, womega, whist,
            estar, gstar, damp, mu, mur,
            lo, hi, periodic, feed_order, counters, scratch,
            mesh_org, mesh_tan, mesh_nrm, mesh_len, mesh_par, mesh_motion, mesh_mat, mids, mhist,
            cid, cgeo, bfate, bpanel, bexit_x, bbound, bland):
    """Advance ``nsteps`` steps of ``dt`` (s) from time ``t0`` (s).

    counters: [pair count, feed pointer, rebuild flag, rebuilds, feed blocked].
    mesh_motion: [A ê_x, A ê_y, A ê_z (m), ω (rad/s)] of the screen; bfate: 1 undersize
    (bpanel: which panel), 2 oversize, 3 left a closed side of the domain; bland: time (s) of
    a body's first contact with the deck (or of its fall through it untouched). Returns
    (status, index, steps done, largest overlap ratio); on OVERFLOW ``index`` is the pair
    capacity needed and the call must be repeated with ``resume=True``."""
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    h = 0.5 * dt
    nb = bx.shape[0]
    ns = sx.shape[0]
    nw = wp0.shape[0]
    length0, length1, length2 = hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]
    per0, per1, per2 = periodic[0], periodic[1], periodic[2]
    max_ratio = 0.0
    mux = muy = muz = mvx = mvy = mvz = 0.0
    half_skin2 = 0.25 * skin * skin
    abody = np.empty(nb, np.int64)       # the active bodies and spheres, ascending: the loops
    asph = np.empty(ns, np.int64)        # of the step visit them in the order of 0..n
    na, nsa = active_lists(bstate, sactive, abody, asph)
    changed = False
    for step in range(nsteps):
        t1 = t0 + (step + 1) * dt
        if MESH:
            msn = math.sin(mesh_motion[3] * t1)
            mcs = mesh_motion[3] * math.cos(mesh_motion[3] * t1)
            mux, muy, muz = mesh_motion[0] * msn, mesh_motion[1] * msn, mesh_motion[2] * msn
            mvx, mvy, mvz = mesh_motion[0] * mcs, mesh_motion[1] * mcs, mesh_motion[2] * mcs
        if not (resume and step == 0):
            # ---- first half kick and drift
            for ia in range(na):
                b = abody[ia]
                if bstate[b] != 1:
                    continue
                kick(b, h, gx, gy, gz, bv, bw, bq, bmass, binertia, bforce, btorque, broll)
                bx[b, 0] += dt * bv[b, 0]
                bx[b, 1] += dt * bv[b, 1]
                bx[b, 2] += dt * bv[b, 2]
                if CLUMPS:
                    wx, wy, wz = midpoint_rotation(bq[b], binertia[b], bw[b, 0], bw[b, 1],
                                                   bw[b, 2], dt, scratch)
                    bw[b, 0], bw[b, 1], bw[b, 2] = wx, wy, wz
                if CLOSED:
                    for k in range(3):
                        if not periodic[k] and (bx[b, k] < lo[k] or bx[b, k] > hi[k]):
                            bstate[b] = 2
                            changed = True
                            bexit_t[b] = t1
                            bfate[b] = 3
                            bexit_x[b, 0], bexit_x[b, 1], bexit_x[b, 2] = bx[b, 0], bx[b, 1], bx[b, 2]
                if MESH and bstate[b] == 1:
                    fate, panel = classify(bx[b, 0] - mux, bx[b, 1] - muy, bx[b, 2] - muz, bbound[b],
                                           mesh_org, mesh_tan, mesh_nrm, mesh_len,
                                           mesh_par[6], mesh_par[WIRE_R])
                    if fate != 0:
                        if math.isnan(bland[b]):
                            bland[b] = t1
                        bstate[b] = 2
                        changed = True
                        bfate[b] = fate
                        bpanel[b] = panel
                        bexit_t[b] = t1
                        bexit_x[b, 0], bexit_x[b, 1], bexit_x[b, 2] = bx[b, 0], bx[b, 1], bx[b, 2]
            if CLUMPS or CLOSED or MESH:
                for ia in range(nsa):
                    s = asph[ia]
                    b = sbody[s]
                    sactive[s] = bstate[b] == 1
                    if CLUMPS and sactive[s]:
                        ox, oy, oz = rotate(bq[b], soff[s, 0], soff[s, 1], soff[s, 2])
                        sx[s, 0] = bx[b, 0] + ox
                        sx[s, 1] = bx[b, 1] + oy
                        sx[s, 2] = bx[b, 2] + oz
            if FEED:
                while counters[1] < feed_order.shape[0]:
                    b = feed_order[counters[1]]
                    if brelease[b] > t1 or (counters[4] > 0 and step % 16 != 0):
                        break
                    free = True
                    for s in range(bsph[b], bsph[b + 1]):
                        if CLUMPS:
                            ox, oy, oz = rotate(bq[b], soff[s, 0], soff[s, 1], soff[s, 2])
                            sx[s, 0] = bx[b, 0] + ox
                            sx[s, 1] = bx[b, 1] + oy
                            sx[s, 2] = bx[b, 2] + oz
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
                        counters[4] = 1      # blocked: retry every 16 steps
                        break
                    counters[4] = 0
                    bstate[b] = 1
                    for s in range(bsph[b], bsph[b + 1]):
                        sactive[s] = True
                    counters[1] += 1
                    counters[2] = 1
                    changed = True
            if changed:                  # bodies left or joined: the active lists again
                na, nsa = active_lists(bstate, sactive, abody, asph)
                changed = False
        # ---- neighbour list
        if PAIRS:
            rebuild = counters[2] != 0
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
            if rebuild:
                if PERIODIC:
                    for b in range(nb):
                        if bstate[b] == 1:
                            for k in range(3):
                                if periodic[k]:
                                    bx[b, k] -= (hi[k] - lo[k]) * math.floor((bx[b, k] - lo[k]) / (hi[k] - lo[k]))
                    if CLUMPS:
                        for s in range(ns):
                            if sactive[s]:
                                b = sbody[s]
                                ox, oy, oz = rotate(bq[b], soff[s, 0], soff[s, 1], soff[s, 2])
                                sx[s, 0] = bx[b, 0] + ox
                                sx[s, 1] = bx[b, 1] + oy
                                sx[s, 2] = bx[b, 2] + oz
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
                count = build_pairs(sx, srad, sbody, sactive, glo, ghi, periodic, skin, CLUMPS,
                                    FRICTION, pstart, pj, phist, nstart, nj, nhist)
                if count > nj.shape[0]:
                    return OVERFLOW, count, step, max_ratio
                pstart[:] = nstart
                pj[:count] = nj[:count]
                if FRICTION:
                    phist[:count] = nhist[:count]
                counters[0] = count
                counters[2] = 0
                counters[3] += 1
                for s in range(ns):
                    sx0[s, 0], sx0[s, 1], sx0[s, 2] = sx[s, 0], sx[s, 1], sx[s, 2]
        # ---- forces
        for ia in range(na):
            b = abody[ia]
            if bstate[b] == 1:
                for k in range(3):
                    bforce[b, k] = 0.0
                    btorque[b, k] = 0.0
                if ROLLING:
                    broll[b] = 0.0
        if PAIRS:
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
                            return OVERLAP, i, step, max_ratio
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
        if WALLS:
            for w in range(nw):
                px, py, pz = wp0[w, 0], wp0[w, 1], wp0[w, 2]
                uvx, uvy, uvz = 0.0, 0.0, 0.0
                if MOVING:
                    sn = math.sin(womega[w] * t1)
                    cs = womega[w] * math.cos(womega[w] * t1)
                    px += wamp[w, 0] * sn
                    py += wamp[w, 1] * sn
                    pz += wamp[w, 2] * sn
                    uvx, uvy, uvz = wamp[w, 0] * cs, wamp[w, 1] * cs, wamp[w, 2] * cs
                nx, ny, nz = wn[w, 0], wn[w, 1], wn[w, 2]
                mw = wmat[w]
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
                            return OVERLAP, i, step, max_ratio
                    h0, h1, h2 = 0.0, 0.0, 0.0
                    if FRICTION:
                        h0, h1, h2 = whist[i, w, 0], whist[i, w, 1], whist[i, w, 2]
                    hx, hy, hz = flat_contact(
                        i, nx, ny, nz, delta, d, uvx, uvy, uvz, mw, h0, h1, h2, dt,
                        bx, bv, bw, bmass, bforce, btorque, broll,
                        sbody, smat, sx, estar, gstar, damp, mu, mur)
                    if FRICTION:
                        whist[i, w, 0], whist[i, w, 1], whist[i, w, 2] = hx, hy, hz
        if MESH:
            for ia in range(nsa):
                i = asph[ia]
                if not sactive[i]:
                    continue
                nc = wire_contacts(sx[i, 0] - mux, sx[i, 1] - muy, sx[i, 2] - muz, srad[i],
                                   mesh_org, mesh_tan, mesh_nrm, mesh_len, mesh_par, cid, cgeo)
                if nc > 0 and math.isnan(bland[sbody[i]]):
                    bland[sbody[i]] = t1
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
                            return OVERLAP, i, step, max_ratio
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
                    hx, hy, hz = flat_contact(
                        i, cgeo[c, 0], cgeo[c, 1], cgeo[c, 2], delta, cgeo[c, 4], mvx, mvy, mvz,
                        mesh_mat, h0, h1, h2, dt,
                        bx, bv, bw, bmass, bforce, btorque, broll,
                        sbody, smat, sx, estar, gstar, damp, mu, mur)
                    if FRICTION:
                        mhist[i, slot, 0], mhist[i, slot, 1], mhist[i, slot, 2] = hx, hy, hz
        # ---- second half kick
        for ia in range(na):
            b = abody[ia]
            if bstate[b] != 1:
                continue
            kick(b, h, gx, gy, gz, bv, bw, bq, bmass, binertia, bforce, btorque, broll)
            if not (math.isfinite(bv[b, 0]) and math.isfinite(bv[b, 1]) and math.isfinite(bv[b, 2])
                    and math.isfinite(bw[b, 0]) and math.isfinite(bw[b, 1]) and math.isfinite(bw[b, 2])):
                return NAN, b, step, max_ratio
    return OK, -1, nsteps, max_ratio
