"""The step, written once for every effect; ``dem.core.kernels.compiled`` makes copies of this
module with the switches below frozen, so the code of a switched-off effect is compiled away
(no neighbour grid without particle–particle contacts, no tangential spring without friction,
no orientation without clumps), and numba caches each copy's machine code on disk. Imports are
absolute, so that a copy outside the package imports the same kernels.

One step (velocity Verlet) is a sequence of stages, each a function compiled on its own (not
inlined into ``advance``: each stage is compiled once per set of the switches it reads, and
shared by the sets of effects that agree on them; a call costs a few tens of nanoseconds a
step): ``move`` (where owed, the last step's second half kick; first half kick, drift,
rotation, removal, the spheres placed, the forces zeroed, the skin checked), ``release`` (the
feed), where the list is stale ``neighbour_list`` and ``split_pairs``, ``pair_forces``, and
``body_forces`` (planes and wires, then, at a call's last step, the second half kick; at the
others the next step's ``move`` gives it by the same forces, in the pass of its first: the
same bits). Three of them loop over the particles in parallel on threads: each such loop
costs the threads a start and a wait (a few microseconds), so the work of a body is done in
as few of them as the order of the forces allows. The contact law of a sphere on a plane
runs in batches, like the pairs' (``plane_batch``); on a wire, it is compiled on its own
(``flat_force``). The normal damping
of each contact is implicit in the end-of-step normal velocity, which keeps the restitution of
short, strongly damped contacts accurate; the other forces on the two bodies enter that
velocity from the last step (each body's ``prev_force``, less the contact's own normal force of
the last step, kept in its history), so a contact at rest carries its load by its elastic force
alone.

Every force on a body is summed in one fixed order, whatever the number of threads: its pair
forces in ascending pair order, then the planes', then the wires'. ``pair_forces`` runs the
pair list in one chunk per thread and adds a force in place wherever that chunk holds the
body's first pair; the few other sides (bodies whose pairs span two chunks) wait in slots,
laid out body by body in pair order, that ``body_forces`` reads one after the other and adds.
Planes and wires are summed per body. So a run is
deterministic and bit-identical on 1 and on any number of threads.

A helper inlined into a loop reads the arrays it is given before its first branch and writes
them after its last (``kick_flat``, ``pair_contact``), or takes scalars (``dem.core.kernels.rigid``):
numba counts a reference to each array argument of an inlined call, and where an array is
touched inside a branch those counts stay in the loop as atomic operations at every call (on
a dense bed they took about a third of the serial step's time). A parallel loop writes
through arrays bound before it, never through a record's field (numba's parallel loops lost
``bodies.force[b, k] = 0.0`` written so). The step calls none of numba's thread functions
(``get_num_threads``, ``get_thread_id``): they keep numba from caching its machine code, so
the thread count is an argument of ``advance``.
"""
import math

import numpy as np
from numba import prange

from dem.core.kernels.contact import hertz_mindlin
from dem.core.kernels.jit import inline, kernel, lean_kernel, parallel_kernel
from dem.core.kernels.mesh import DISCHARGE, MAX_WIRE_CONTACTS, WIRE_R, classify, near_deck, wire_contacts
from dem.core.kernels.neighbours import build_pairs, min_image
from dem.core.kernels.records import (ACTIVE, FEED_BLOCKED, FEED_NEXT, FEED_RETRY, LOST, MOTION_OMEGA,
                                 MOTION_X, MOTION_Y, MOTION_Z, NAN, NORMAL_FORCE, OK, OVERFLOW, OVERLAP,
                                 PAIR_COUNT, REBUILD, REBUILDS, REMOVED)
from dem.core.kernels.rigid import (SERIES_ANGLE, inertia_apply, inverse_inertia_apply, spin_by, turn, turn_exact,
                                    turn_series)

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
#: the threaded copy (threads > 1): its loops are parallel and the pair list has one chunk
#: per thread; the same sums in the same order either way
PARALLEL = True
#: each switch and the dem.core.scene.Effects field it is set from
SWITCHES = {"PAIRS": "pairs", "WALLS": "walls", "FRICTION": "friction", "ROLLING": "rolling",
            "CLUMPS": "clumps", "MOVING": "moving_walls", "PERIODIC": "periodic", "CLOSED": "closed",
            "FEED": "feed", "MESH": "mesh"}

#: a stage with parallel loops: compiled on its own, threaded in a PARALLEL copy
stage = parallel_kernel if PARALLEL else lean_kernel


@lean_kernel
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
def nonneg(i):
    """Index i (>= 0) with its sign bit masked: the same number, but one LLVM knows is not
    negative, so that each array access through it skips numba's negative-index check (a
    compare and a select)."""
    return i & 0x7FFF_FFFF_FFFF_FFFF


@inline
def body_of(sbody, s):
    """The body of sphere s: without clumps every body is one sphere, its own index."""
    return nonneg(sbody[s]) if CLUMPS else s


@inline
def kicked(h, gx, gy, gz, mass, i0, i1, i2, qw, qx, qy, qz, vx, vy, vz, w0, w1, w2, fx, fy, fz, tx, ty, tz, roll):
    """A body's velocity (m/s) and angular velocity (rad/s) after a half kick (h = dt/2, s) by
    its force (N), torque (N m) and gravity (m/s²), for its mass (kg), principal inertia (kg m²)
    and orientation q (clumps; else i0 alone and no q). Rolling friction (capacity ``roll`` =
    Σ μ_r F_n R, N m) opposes the resulting spin and may stop it, never reverse it. Numbers in,
    numbers out: a loop that reads and writes its bodies at fixed distances in memory
    (``kick_flat``) runs it over several bodies at once in SIMD registers."""
    inv_m = 1.0 / mass
    vx = vx + h * (fx * inv_m + gx)
    vy = vy + h * (fy * inv_m + gy)
    vz = vz + h * (fz * inv_m + gz)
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
    return vx, vy, vz, wx, wy, wz


#: unsigned indices: numba adds no check for a negative index, so the compiler sees a body's
#: numbers at fixed distances (``kick_flat``)
U1, U2, U3, U4 = np.uint64(1), np.uint64(2), np.uint64(3), np.uint64(4)


@inline
def flat_rows(bodies):
    """The body arrays that a half kick reads, each flat (row b of a 3-column array at 3b …):
    velocity, angular velocity, force, torque, inertia, orientation."""
    return (bodies.v.reshape(-1), bodies.w.reshape(-1), bodies.force.reshape(-1), bodies.torque.reshape(-1),
            bodies.inertia.reshape(-1), bodies.q.reshape(-1))


@inline
def kick_flat(b, h, gx, gy, gz, bstate, bmass, broll, rows):
    """Half kick (``kicked``) of body b (unsigned) if it is active, through the flat ``rows``
    (``flat_rows``): a loop over bodies calling it runs over several at once in SIMD registers
    (an inactive body's numbers are written back as they were, a choice, not a jump). Returns
    whether it is active and its new velocity and angular velocity."""
    vf, wf, ff, tf, inf, qf = rows
    on = bstate[b] == ACTIVE
    k = U3 * b
    i0 = inf[k]
    i1, i2, qw, qx, qy, qz = i0, i0, 1.0, 0.0, 0.0, 0.0
    if CLUMPS:
        i1, i2 = inf[k + U1], inf[k + U2]
        qw, qx, qy, qz = qf[U4 * b], qf[U4 * b + U1], qf[U4 * b + U2], qf[U4 * b + U3]
    v0, v1, v2, w0, w1, w2 = vf[k], vf[k + U1], vf[k + U2], wf[k], wf[k + U1], wf[k + U2]
    vx, vy, vz, wx, wy, wz = kicked(h, gx, gy, gz, bmass[b], i0, i1, i2, qw, qx, qy, qz, v0, v1, v2, w0, w1, w2,
                                    ff[k], ff[k + U1], ff[k + U2], tf[k], tf[k + U1], tf[k + U2],
                                    broll[b] if ROLLING else 0.0)
    vf[k], vf[k + U1], vf[k + U2] = (vx, vy, vz) if on else (v0, v1, v2)
    wf[k], wf[k + U1], wf[k + U2] = (wx, wy, wz) if on else (w0, w1, w2)
    return on, vx, vy, vz, wx, wy, wz


#: bodies that a run of the kicks' loops may pass over between two active ones (``body_run``)
RUN_GAP = 8


@inline
def body_run(abody, ia, a1):
    """The bodies b0 ≤ b < b1 (unsigned) from abody[ia] on, as far as abody[:a1] (ascending)
    goes on with gaps of at most RUN_GAP bodies, and the index in abody after them: a loop over
    such a run kicks each of its bodies (the inactive ones' numbers written back as they were)
    in SIMD registers, and a screen whose active bodies lie far apart runs few inactive ones."""
    b0 = abody[ia]
    b = b0
    ia += 1
    while ia < a1 and abody[ia] - b <= RUN_GAP:
        b = abody[ia]
        ia += 1
    return np.uint64(b0), np.uint64(b + 1), ia


@inline
def kick_drift(b, h, dt, gx, gy, gz, bstate, bmass, broll, rows, xf):
    """First half kick (``kick_flat``) and drift over dt (s) of body b (unsigned) if it is
    active; xf: the body positions, flat."""
    on, vx, vy, vz, _, _, _ = kick_flat(b, h, gx, gy, gz, bstate, bmass, broll, rows)
    k = U3 * b
    x0, x1, x2 = xf[k], xf[k + U1], xf[k + U2]
    xf[k], xf[k + U1], xf[k + U2] = (x0 + dt * vx, x1 + dt * vy, x2 + dt * vz) if on else (x0, x1, x2)


@inline
def kick_checked(b, h, gx, gy, gz, bstate, bmass, broll, rows, finite):
    """Second half kick (``kick_flat``) of body b (unsigned) if it is active; finite[b]:
    whether its velocity and angular velocity are still finite. Returns 1 where they are not."""
    on, vx, vy, vz, wx, wy, wz = kick_flat(b, h, gx, gy, gz, bstate, bmass, broll, rows)
    ok = not on or (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(vz) and math.isfinite(wx)
                    and math.isfinite(wy) and math.isfinite(wz))
    finite[b] = ok
    return 0 if ok else 1


@inline
def flat_contact(st, nx, ny, nz, delta, arm, surface, mat, h0, h1, h2, fprev, dt):
    """Sphere i (st: ``sphere_state``) on a flat surface (plane or wire: R* = R_i, m* = body
    mass) of materials ``mat`` (``pair_material`` of the sphere's and the surface's);
    ``surface`` = its velocity (m/s, 3) and gravity less its acceleration (m/s², 3); unit
    normal n towards the sphere, ``arm`` = distance (m) from the sphere's centre to the contact
    point; fprev: this contact's normal force of the last step (N). Returns the force (N) and
    torque (N m) on the body, its rolling-torque capacity (N m), the new tangential spring (m)
    and the normal force (N)."""
    uvx, uvy, uvz, rgx, rgy, rgz = surface
    mass, wix, wiy, wiz = st[5], st[9], st[10], st[11]
    ri_ = arm + delta
    aix, aiy, aiz = -arm * nx, -arm * ny, -arm * nz
    if CLUMPS:
        aix += st[12]
        aiy += st[13]
        aiz += st[14]
    vx = st[6] + wiy * aiz - wiz * aiy - uvx
    vy = st[7] + wiz * aix - wix * aiz - uvy
    vz = st[8] + wix * aiy - wiy * aix - uvz
    a_other = ((st[15] * nx + st[16] * ny + st[17] * nz - fprev) / mass
               + rgx * nx + rgy * ny + rgz * nz)
    e_star, g_star, damping, mu_s, mu_r = mat
    fn, fnt, fx, fy, fz, hx, hy, hz = hertz_mindlin(
        delta, nx, ny, nz, vx, vy, vz, ri_, mass, e_star, g_star, damping, mu_s, FRICTION, h0, h1, h2, dt,
        a_other)
    roll = mu_r * fn * arm if ROLLING else 0.0    # |T| = μ_r F_n R_i (Eq. 7)
    return (fx, fy, fz, aiy * fz - aiz * fy, aiz * fx - aix * fz, aix * fy - aiy * fx, roll, hx, hy, hz,
            fnt)


@lean_kernel
def flat_force(st, nx, ny, nz, delta, arm, surface, mat, h0, h1, h2, fprev, dt):
    """``flat_contact`` of a sphere on a wire, compiled on its own and given numbers, not
    arrays (a call then costs a few nanoseconds)."""
    return flat_contact(st, nx, ny, nz, delta, arm, surface, mat, h0, h1, h2, fprev, dt)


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


#: rows of the scratch of ``rotate``, one column per active body
ROT_Q, ROT_I, ROT_W, ROT_L, ROT_N, ROT_SIN, ROT_COS, ROT_H, ROT_ROWS = 0, 4, 7, 10, 13, 14, 15, 16, 19


@inline
def half_turns(n, w2, sn, cs, h):
    """sn[k], cs[k] = sin(a)/|ω|, cos(a) for a = |ω| h/2 and |ω|² = w2[k], k < n: the series
    (``turn_series``) in a loop free of calls, then libm for the rare larger angles."""
    for k in range(n):
        sn[k], cs[k] = turn_series(w2[k], h)
    limit = (2.0 * SERIES_ANGLE / h) ** 2
    for k in range(n):
        if w2[k] > limit:
            sn[k], cs[k] = turn_exact(w2[k], h)


@inline
def rotate(a0, a1, dt, abody, bstate, bq, binertia, bw, rot, rbody):
    """Second-order (midpoint) rotation over dt (s) at constant angular momentum of the active
    bodies abody[a0:a1]: L = I ω; q½ = q turned by ω for dt/2; ω½ = I(q½)⁻¹ L; q' = q turned by
    ω½ for dt; ω' = I(q')⁻¹ L. Computed in passes over the scratch ``rot`` (rows ROT_*, a column
    per body; rbody: their bodies): the arithmetic in loops free of calls, which numba
    vectorises, the turns by their series (``half_turns``). The passes run from column 0: numba
    checks an index it cannot prove non-negative at every access, and vectorises no such loop
    (a run of the passes from column a0 took twice as long)."""
    qw, qx, qy, qz = rot[ROT_Q], rot[ROT_Q + 1], rot[ROT_Q + 2], rot[ROT_Q + 3]
    i0, i1, i2 = rot[ROT_I], rot[ROT_I + 1], rot[ROT_I + 2]
    wx, wy, wz = rot[ROT_W], rot[ROT_W + 1], rot[ROT_W + 2]
    lx, ly, lz = rot[ROT_L], rot[ROT_L + 1], rot[ROT_L + 2]
    hx, hy, hz = rot[ROT_H], rot[ROT_H + 1], rot[ROT_H + 2]
    w2, sn, cs = rot[ROT_N], rot[ROT_SIN], rot[ROT_COS]
    h = 0.5 * dt
    n = 0
    for ia in range(a0, a1):                        # the active bodies' numbers, packed
        b = abody[ia]
        if bstate[b] == ACTIVE:
            rbody[n] = b
            qw[n], qx[n], qy[n], qz[n] = bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3]
            i0[n], i1[n], i2[n] = binertia[b, 0], binertia[b, 1], binertia[b, 2]
            wx[n], wy[n], wz[n] = bw[b, 0], bw[b, 1], bw[b, 2]
            n += 1
    for k in range(n):
        lx[k], ly[k], lz[k] = inertia_apply(qw[k], qx[k], qy[k], qz[k], i0[k], i1[k], i2[k], wx[k], wy[k], wz[k])
        w2[k] = wx[k] * wx[k] + wy[k] * wy[k] + wz[k] * wz[k]
    half_turns(n, w2, sn, cs, h)
    for k in range(n):
        pw, px, py, pz = spin_by(qw[k], qx[k], qy[k], qz[k], wx[k], wy[k], wz[k], sn[k], cs[k])
        mx, my, mz = inverse_inertia_apply(pw, px, py, pz, i0[k], i1[k], i2[k], lx[k], ly[k], lz[k])
        hx[k], hy[k], hz[k] = mx, my, mz
        w2[k] = mx * mx + my * my + mz * mz
    half_turns(n, w2, sn, cs, dt)
    for k in range(n):
        pw, px, py, pz = spin_by(qw[k], qx[k], qy[k], qz[k], hx[k], hy[k], hz[k], sn[k], cs[k])
        qw[k], qx[k], qy[k], qz[k] = pw, px, py, pz
        wx[k], wy[k], wz[k] = inverse_inertia_apply(pw, px, py, pz, i0[k], i1[k], i2[k], lx[k], ly[k], lz[k])
    for k in range(n):
        b = rbody[k]
        bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3] = qw[k], qx[k], qy[k], qz[k]
        bw[b, 0], bw[b, 1], bw[b, 2] = wx[k], wy[k], wz[k]


@lean_kernel
def move_chunk(a0, a1, t1, dt, gx, gy, gz, mux, muy, muz, half_skin2, bodies, spheres, mesh, run, abody, rot,
               rbody, owed, finite):
    """``move`` for the active bodies abody[a0:a1] (``owed``: the last step's second half kick
    first, ``kick_checked`` into finite); returns how many of them left, how many of their
    spheres moved more than half the skin (half_skin2: its square, m²) since the last rebuild
    and how many velocities are no longer finite after the owed kick (then nothing else is
    done)."""
    h = 0.5 * dt
    bx, bw, bq, bstate, bmass, binertia = (bodies.x, bodies.w, bodies.q, bodies.state, bodies.mass,
                                           bodies.inertia)
    bforce, btorque, broll, bland, bbound = bodies.force, bodies.torque, bodies.roll, bodies.landing, bodies.bound
    bexit_t, bfate, bexit_x, bpanel, bprev = (bodies.exit_time, bodies.fate, bodies.exit_position, bodies.panel,
                                              bodies.prev_force)
    first, soff, sx, sx0, sactive = spheres.first, spheres.offset, spheres.x, spheres.x0, spheres.active
    lo, hi, periodic = run.lo, run.hi, run.periodic
    org, tan, nrm, length = mesh.origin, mesh.tangent, mesh.normal, mesh.length
    discharge, wire_r = mesh.par[DISCHARGE], mesh.par[WIRE_R]
    left = 0
    bad = 0
    rows = flat_rows(bodies)
    xf = bx.reshape(-1)
    ia = a0
    while ia < a1:
        b0, b1, ia = body_run(abody, ia, a1)
        if owed:                     # both kicks by the same forces, in one pass over the bodies
            for b in range(b0, b1):
                bad += kick_checked(b, h, gx, gy, gz, bstate, bmass, broll, rows, finite)
                kick_drift(b, h, dt, gx, gy, gz, bstate, bmass, broll, rows, xf)
        else:
            for b in range(b0, b1):
                kick_drift(b, h, dt, gx, gy, gz, bstate, bmass, broll, rows, xf)
    if bad:
        return 0, 0, bad
    if CLUMPS:
        rotate(a0, a1, dt, abody, bstate, bq, binertia, bw, rot, rbody)
    if CLOSED or MESH:
        for ia in range(a0, a1):
            b = abody[ia]
            if bstate[b] != ACTIVE:
                continue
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
    moved = 0
    for ia in range(a0, a1):
        b = abody[ia]
        on = bstate[b] == ACTIVE
        if on:                       # the last contact force kept, the sums zeroed for this step's
            bprev[b, 0], bprev[b, 1], bprev[b, 2] = bforce[b, 0], bforce[b, 1], bforce[b, 2]
            bforce[b, 0], bforce[b, 1], bforce[b, 2] = 0.0, 0.0, 0.0
            btorque[b, 0], btorque[b, 1], btorque[b, 2] = 0.0, 0.0, 0.0
            if ROLLING:
                broll[b] = 0.0
        s0, s1 = spheres_of(first, b)
        for s in range(s0, s1):
            if CLUMPS or CLOSED or MESH:             # spheres follow their body
                sactive[s] = on
                if CLUMPS and on:
                    sphere_at(s, b, bx, bq, soff, sx)
            if PAIRS and on:
                dx, dy, dz = sx[s, 0] - sx0[s, 0], sx[s, 1] - sx0[s, 1], sx[s, 2] - sx0[s, 2]
                if dx * dx + dy * dy + dz * dz > half_skin2:
                    moved += 1
    return left, moved, 0


@stage
def move(t1, dt, gx, gy, gz, mux, muy, muz, skin, bodies, spheres, mesh, run, abody, na, nchunks, rot, rbody, owed,
         finite):
    """Stage 1: where ``owed``, the last step's second half kick of each active body (its
    forces' and the same as ``body_forces``' would have been: the same bits; finite[b]: whether
    body b's velocities still are, ``kick_checked``); first half kick, drift and rotation
    (``rotate``) of each active body; a body
    outside a closed side of the domain is lost, one below a panel's mesh is undersize, one
    past the discharge end oversize (``classify``); then each body still active keeps its last
    contact force as ``prev_force`` and zeroes its force, torque and rolling capacity for this
    step's sums, its spheres follow it (position, clumps; active or not), and they are checked
    against the pair list's skin (m). Returns whether a body left, whether a sphere moved more
    than half the skin since the last rebuild and whether a velocity of the owed kick is no
    longer finite (``first_not_finite``). Bodies are independent: a parallel loop over
    ``nchunks`` runs of them (``move_chunk``; rot[c], rbody[c]: ``rotate``'s scratch of run c),
    one parallel loop for all (each costs the threads a start and a wait)."""
    left = 0
    moved = 0
    bad = 0
    half_skin2 = 0.25 * skin * skin
    for c in prange(nchunks):                       # an int64 c: one compiled chunk for any loop
        k = np.int64(c)
        nleft, nmoved, nbad = move_chunk((k * na) // nchunks, ((k + 1) * na) // nchunks, t1, dt, gx, gy, gz, mux,
                                         muy, muz, half_skin2, bodies, spheres, mesh, run, abody, rot[k], rbody[k],
                                         owed, finite)
        left += nleft
        moved += nmoved
        bad += nbad
    return left > 0, moved > 0, bad > 0


@inline
def sphere_at(s, b, bx, bq, soff, sx):
    """Put sphere s of body b at the body's centre plus its rotated offset."""
    ox, oy, oz = turn(bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3], soff[s, 0], soff[s, 1], soff[s, 2])
    sx[s, 0] = bx[b, 0] + ox
    sx[s, 1] = bx[b, 1] + oy
    sx[s, 2] = bx[b, 2] + oz


@lean_kernel
def release(step, t1, bodies, spheres, run):
    """Stage 2, the feed: release the bodies due by t1 (s), in order, each only where none of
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


@kernel
def neighbour_list(skin, bodies, spheres, pairs, run):
    """Stage 3, where the list is stale (asked for by a body that joined, or a sphere moved more
    than half the skin, ``move``): periodic bodies wrapped into the domain, the pair list built
    anew (``build_pairs``, skin in m). Returns (OK, 0), or (OVERFLOW, the pair capacity needed;
    the rebuild stays asked for)."""
    sx, sx0, sactive, counters = spheres.x, spheres.x0, spheres.active, run.counters
    lo, hi, periodic = run.lo, run.hi, run.periodic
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
    glo, ghi = np.empty(3), np.empty(3)
    for k in range(3):
        glo[k], ghi[k] = lo[k], hi[k]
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
                        pairs.start, pairs.j, pairs.history, pairs.new_start, pairs.new_j, pairs.new_history)
    if count > pairs.new_j.shape[0]:
        counters[REBUILD] = 1
        return OVERFLOW, count
    for i in range(pairs.start.shape[0]):
        pairs.start[i] = pairs.new_start[i]
    for p in range(count):
        pairs.j[p] = pairs.new_j[p]
        for k in range(pairs.history.shape[1]):
            pairs.history[p, k] = pairs.new_history[p, k]
    counters[PAIR_COUNT] = count
    counters[REBUILD] = 0
    counters[REBUILDS] += 1
    for s in range(ns):
        sx0[s, 0], sx0[s, 1], sx0[s, 2] = sx[s, 0], sx[s, 1], sx[s, 2]
    return OK, 0


#: bits of ``pside`` (``split_pairs``, a byte a pair): the pair's sides summed in slots; whether
#: it touched when ``pair_forces`` last walked it (set at each rebuild, so that the first walk
#: resets the history of every pair apart; a pair apart whose bit is clear has a history of
#: zeros already)
SIDES, TOUCHED = 3, 4
U8_SIDES = np.uint8(SIDES)


@kernel
def split_pairs(sbody, pstart, pj, nb, nchunks, cfirst, low, pside, pentry, bstart):
    """After each rebuild: the rows of the pair list in ``nchunks`` chunks of about equal pair
    counts (chunk c: the pairs of spheres cfirst[c]:cfirst[c + 1]), and who sums what.

    A body's pair forces are summed in ascending pair order. Chunk c adds a pair's force in
    place to a body whose first listed pair is in chunk c (low[b]); every other side of a pair
    (pside[p]: bit 0 its first sphere's, bit 1 its second's) goes to a slot and is added
    afterwards, per body in ascending pair order: the body's slots are the entries
    bstart[b]:bstart[b + 1], its sides in ascending pair order, and side k of pair p (0: its
    first sphere's, 1: its second's) has entry pentry[p, k] (−1: in place), so ``body_forces``
    reads a body's slots one after the other. The sums are the same for any number of chunks."""
    ns = pstart.shape[0] - 1
    npairs = pstart[ns]
    cfirst[0] = 0
    for c in range(1, nchunks):
        cfirst[c] = np.searchsorted(pstart, (c * npairs) // nchunks)
    cfirst[nchunks] = ns
    for b in range(nb):
        low[b] = -1
        bstart[b + 1] = 0
    bstart[0] = 0
    for c in range(nchunks):
        for i in range(cfirst[c], cfirst[c + 1]):
            for p in range(pstart[i], pstart[i + 1]):
                bi, bj = sbody[i], sbody[pj[p]]
                if low[bi] < 0:
                    low[bi] = c
                if low[bj] < 0:
                    low[bj] = c
                side = 0
                if low[bi] != c:
                    side |= 1
                    bstart[bi + 1] += 1
                if low[bj] != c:
                    side |= 2
                    bstart[bj + 1] += 1
                pside[p] = side | TOUCHED
    for b in range(nb):
        bstart[b + 1] += bstart[b]
    fill = bstart[:nb].copy()
    for i in range(ns):                              # ascending p
        for p in range(pstart[i], pstart[i + 1]):
            pentry[p, 0] = pentry[p, 1] = -1
            for k in range(2):
                if pside[p] & (1 << k):
                    b = sbody[i] if k == 0 else sbody[pj[p]]
                    pentry[p, k] = fill[b]
                    fill[b] += 1


@inline
def sphere_state(s, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat):
    """Sphere s and its body as numbers: position (m, 3), radius (m), material, body mass (kg),
    body velocity (m/s, 3) and angular velocity (rad/s, 3), offset from the body's centre (m,
    3; zero without clumps), the body's contact force of the last step (N, 3)."""
    b = body_of(sbody, s)
    cx = cy = cz = 0.0
    if CLUMPS:
        cx, cy, cz = sx[s, 0] - bx[b, 0], sx[s, 1] - bx[b, 1], sx[s, 2] - bx[b, 2]
    return (sx[s, 0], sx[s, 1], sx[s, 2], srad[s], smat[s], bmass[b], bv[b, 0], bv[b, 1], bv[b, 2],
            bw[b, 0], bw[b, 1], bw[b, 2], cx, cy, cz, bprev[b, 0], bprev[b, 1], bprev[b, 2])


@inline
def separation(xi, yi, zi, ri, xj, yj, zj, rj, length0, length1, length2, per0, per1, per2):
    """Spheres i at (xi, yi, zi) of radius ri and j at (xj, yj, zj) of radius rj (m): x_i − x_j
    (m, the shortest periodic image), its square (m²) and the sum of their radii (m); they
    touch where r2 < rs²."""
    dx = xi - xj
    dy = yi - yj
    dz = zi - zj
    rs = ri + rj
    if PERIODIC:
        dx = min_image(dx, length0, per0)
        dy = min_image(dy, length1, per1)
        dz = min_image(dz, length2, per2)
    return dx, dy, dz, dx * dx + dy * dy + dz * dz, rs


@inline
def pair_material(mi, mj, estar, gstar, damp, mu, mur):
    """The law's numbers of the pair of materials mi, mj: E*, G* (Pa), damping factor, sliding and
    rolling friction (``dem.core.kernels.records.Materials``; μ_r zero without rolling)."""
    return estar[mi, mj], gstar[mi, mj], damp[mi, mj], mu[mi, mj], mur[mi, mj] if ROLLING else 0.0


@inline
def pair_contact(si, sj, dx, dy, dz, r2, dt, mat, h0, h1, h2, fprev):
    """The contact of touching spheres i and j (``sphere_state``) at separation (dx, dy, dz),
    r2 (``separation``), of materials ``mat`` (``pair_material``), whose normal force of the
    last step was fprev (N): (overlap (m), the smaller radius (m), force on i (N), torque on i's
    body and the torque to subtract from j's (N m), rolling capacities of both (N m), new
    spring (m), normal force (N)). Only the radius, mass, velocities, offset and last force of
    each sphere's state are read."""
    ri, mass_i, vix, viy, viz, wix, wiy, wiz, cix, ciy, ciz = (si[3], si[5], si[6], si[7], si[8],
                                                               si[9], si[10], si[11], si[12], si[13], si[14])
    rj, mass_j, vjx, vjy, vjz, wjx, wjy, wjz, cjx, cjy, cjz = (sj[3], sj[5], sj[6], sj[7], sj[8],
                                                               sj[9], sj[10], sj[11], sj[12], sj[13], sj[14])
    e_star, g_star, damping, mu_s, mu_r = mat
    rs = ri + rj
    dist = math.sqrt(r2)
    if dist > 1e-9 * rs:
        inv = 1.0 / dist
        nx, ny, nz = dx * inv, dy * inv, dz * inv
    else:
        nx, ny, nz = 0.0, 0.0, 1.0
    delta = rs - dist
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
    # the other forces' normal relative acceleration (last step): each body's force less this
    # contact's own (+fprev n on i, −fprev n on j); gravity acts on both alike
    fin = si[15] * nx + si[16] * ny + si[17] * nz - fprev
    fjn = sj[15] * nx + sj[16] * ny + sj[17] * nz + fprev
    mass_ij = mass_i * mass_j
    a_other = (fin * mass_j - fjn * mass_i) / mass_ij
    fn, fnt, fx, fy, fz, hx, hy, hz = hertz_mindlin(
        delta, nx, ny, nz, vx, vy, vz, ri * rj / rs, mass_ij / (mass_i + mass_j),
        e_star, g_star, damping, mu_s, FRICTION, h0, h1, h2, dt, a_other)
    roll_i = mu_r * fn * li if ROLLING else 0.0    # |T| = μ_r F_n R on each (Eq. 7)
    roll_j = mu_r * fn * lj if ROLLING else 0.0
    return (delta, min(ri, rj), fx, fy, fz, aiy * fz - aiz * fy, aiz * fx - aix * fz, aix * fy - aiy * fx,
            ajy * fz - ajz * fy, ajz * fx - ajx * fz, ajx * fy - ajy * fx, roll_i, roll_j, hx, hy, hz, fnt)


@inline
def add_to_body(b, fx, fy, fz, tx, ty, tz, roll, bforce, btorque, broll):
    """Add force f (N), torque t (N m) and rolling capacity ``roll`` (N m) to body b."""
    bforce[b, 0] += fx
    bforce[b, 1] += fy
    bforce[b, 2] += fz
    btorque[b, 0] += tx
    btorque[b, 1] += ty
    btorque[b, 2] += tz
    if ROLLING:
        broll[b] += roll


#: contacts in a batch of the pair law (``pair_law``): its inputs and outputs stay in the L1 cache
BATCH = 64
#: the rows of a batch's inputs (``put_contact``), each BATCH long: the separation (dx, dy, dz)
#: and its square, both spheres' states (``put_side``), the materials (``pair_material``), the history
IN_SEP, IN_I, IN_J, IN_MAT, IN_HIST, LAW_IN = 0, 4, 18, 32, 37, 41
#: the rows of a batch's outputs: ``pair_contact``'s results
LAW_OUT = 17


@inline
def put_side(a, row, k, st):
    """What ``pair_contact`` reads of a sphere's state st (``sphere_state``: radius, body mass,
    velocity, angular velocity, offset, last force) into rows row … row + 13 of a batch's
    inputs a (LAW_IN rows of BATCH, flat), contact k (a loop's counter: every row at a fixed
    distance from the first, with no check for a negative index)."""
    a[row * BATCH + k], a[(row + 1) * BATCH + k], a[(row + 2) * BATCH + k] = st[3], st[5], st[6]
    a[(row + 3) * BATCH + k], a[(row + 4) * BATCH + k], a[(row + 5) * BATCH + k] = st[7], st[8], st[9]
    a[(row + 6) * BATCH + k], a[(row + 7) * BATCH + k] = st[10], st[11]
    if CLUMPS:                                   # else the law reads no offset
        a[(row + 8) * BATCH + k], a[(row + 9) * BATCH + k], a[(row + 10) * BATCH + k] = st[12], st[13], st[14]
    a[(row + 11) * BATCH + k], a[(row + 12) * BATCH + k], a[(row + 13) * BATCH + k] = st[15], st[16], st[17]


@inline
def put_contact(a, k, dx, dy, dz, r2, si, sj, mat, h0, h1, h2, fprev):
    """Contact k of a batch's inputs a (``put_side``): the arguments of ``pair_contact``."""
    a[IN_SEP * BATCH + k], a[(IN_SEP + 1) * BATCH + k] = dx, dy
    a[(IN_SEP + 2) * BATCH + k], a[(IN_SEP + 3) * BATCH + k] = dz, r2
    a[IN_HIST * BATCH + k], a[(IN_HIST + 1) * BATCH + k] = h0, h1
    a[(IN_HIST + 2) * BATCH + k], a[(IN_HIST + 3) * BATCH + k] = h2, fprev
    put_side(a, IN_I, k, si)
    put_side(a, IN_J, k, sj)
    a[IN_MAT * BATCH + k], a[(IN_MAT + 1) * BATCH + k], a[(IN_MAT + 2) * BATCH + k] = mat[0], mat[1], mat[2]
    a[(IN_MAT + 3) * BATCH + k], a[(IN_MAT + 4) * BATCH + k] = mat[3], mat[4]


@inline
def side_of(a, row, k):
    """The sphere state of contact k in rows row … row + 13 of a batch's inputs a (``put_side``),
    as ``sphere_state`` lays it out (position and material, which the law does not read, zero)."""
    return (0.0, 0.0, 0.0, a[row * BATCH + k], 0, a[(row + 1) * BATCH + k], a[(row + 2) * BATCH + k],
            a[(row + 3) * BATCH + k], a[(row + 4) * BATCH + k], a[(row + 5) * BATCH + k],
            a[(row + 6) * BATCH + k], a[(row + 7) * BATCH + k], a[(row + 8) * BATCH + k],
            a[(row + 9) * BATCH + k], a[(row + 10) * BATCH + k], a[(row + 11) * BATCH + k],
            a[(row + 12) * BATCH + k], a[(row + 13) * BATCH + k])


@inline
def law_scratch(nchunks, cap):
    """A batch's inputs and outputs, a row per chunk (of the pair law, and of the plane law in
    their first rows), the touching pairs of a pair list of capacity cap (``touching_pairs``)
    and a batch's plane contacts, a row per chunk (``plane_batch``)."""
    return (np.empty((nchunks, max(LAW_IN, PLANE_IN) * BATCH)), np.empty((nchunks, max(LAW_OUT, PLANE_OUT) * BATCH)),
            np.empty((2, cap), np.int64), np.empty((nchunks, 2 * BATCH), np.int64))


#: the rows of a batch of plane contacts' inputs (``put_plane``), each BATCH long: the sphere's
#: state (``put_side``), the plane's normal, the overlap and the arm, the surface (``flat_contact``),
#: the materials, the history; and of its outputs, ``flat_contact``'s results
PL_SIDE, PL_NORMAL, PL_DELTA, PL_ARM, PL_SURFACE, PL_MAT, PL_HIST, PLANE_IN = 0, 14, 17, 18, 19, 25, 30, 34
PLANE_OUT = 11


@inline
def put_plane(a, k, st, nx, ny, nz, delta, arm, surface, mat, h0, h1, h2, fprev):
    """Contact k of a batch of plane contacts' inputs a (flat, PLANE_IN rows of BATCH): the
    arguments of ``flat_contact``."""
    put_side(a, PL_SIDE, k, st)
    a[PL_NORMAL * BATCH + k], a[(PL_NORMAL + 1) * BATCH + k], a[(PL_NORMAL + 2) * BATCH + k] = nx, ny, nz
    a[PL_DELTA * BATCH + k], a[PL_ARM * BATCH + k] = delta, arm
    a[PL_SURFACE * BATCH + k], a[(PL_SURFACE + 1) * BATCH + k] = surface[0], surface[1]
    a[(PL_SURFACE + 2) * BATCH + k], a[(PL_SURFACE + 3) * BATCH + k] = surface[2], surface[3]
    a[(PL_SURFACE + 4) * BATCH + k], a[(PL_SURFACE + 5) * BATCH + k] = surface[4], surface[5]
    a[PL_MAT * BATCH + k], a[(PL_MAT + 1) * BATCH + k], a[(PL_MAT + 2) * BATCH + k] = mat[0], mat[1], mat[2]
    a[(PL_MAT + 3) * BATCH + k], a[(PL_MAT + 4) * BATCH + k] = mat[3], mat[4]
    a[PL_HIST * BATCH + k], a[(PL_HIST + 1) * BATCH + k] = h0, h1
    a[(PL_HIST + 2) * BATCH + k], a[(PL_HIST + 3) * BATCH + k] = h2, fprev


@lean_kernel
def plane_law(n, dt, a, o):
    """``flat_contact`` for plane contacts 0 … n − 1 of a batch (inputs a, ``put_plane``;
    results o, PLANE_OUT rows of BATCH) in one loop, in SIMD registers as ``pair_law``: the
    numbers of each contact alone, bit for bit."""
    for k in range(n):
        out = flat_contact(side_of(a, PL_SIDE, k), a[PL_NORMAL * BATCH + k], a[(PL_NORMAL + 1) * BATCH + k],
                           a[(PL_NORMAL + 2) * BATCH + k], a[PL_DELTA * BATCH + k], a[PL_ARM * BATCH + k],
                           (a[PL_SURFACE * BATCH + k], a[(PL_SURFACE + 1) * BATCH + k],
                            a[(PL_SURFACE + 2) * BATCH + k], a[(PL_SURFACE + 3) * BATCH + k],
                            a[(PL_SURFACE + 4) * BATCH + k], a[(PL_SURFACE + 5) * BATCH + k]),
                           (a[PL_MAT * BATCH + k], a[(PL_MAT + 1) * BATCH + k], a[(PL_MAT + 2) * BATCH + k],
                            a[(PL_MAT + 3) * BATCH + k], a[(PL_MAT + 4) * BATCH + k]),
                           a[PL_HIST * BATCH + k], a[(PL_HIST + 1) * BATCH + k], a[(PL_HIST + 2) * BATCH + k],
                           a[(PL_HIST + 3) * BATCH + k], dt)
        (o[k], o[BATCH + k], o[2 * BATCH + k], o[3 * BATCH + k], o[4 * BATCH + k], o[5 * BATCH + k],
         o[6 * BATCH + k], o[7 * BATCH + k], o[8 * BATCH + k], o[9 * BATCH + k], o[10 * BATCH + k]) = out


@lean_kernel
def plane_batch(n, dt, a, o, wl, sbody, whist, bforce, btorque, broll):
    """A batch's n plane contacts, sphere wl[k] on plane wl[BATCH + k]: the law over all of them
    (``plane_law``), then in their order each one's spring and normal force into its history
    and its force and torques added to its body (compiled on its own, called once a batch)."""
    plane_law(n, dt, a, o)
    for k in range(n):
        s, w = nonneg(wl[k]), nonneg(wl[BATCH + k])
        if FRICTION:
            whist[s, w, 0], whist[s, w, 1], whist[s, w, 2] = o[7 * BATCH + k], o[8 * BATCH + k], o[9 * BATCH + k]
        whist[s, w, NORMAL_FORCE] = o[10 * BATCH + k]
        add_to_body(body_of(sbody, s), o[k], o[BATCH + k], o[2 * BATCH + k], o[3 * BATCH + k], o[4 * BATCH + k],
                    o[5 * BATCH + k], o[6 * BATCH + k], bforce, btorque, broll)


@lean_kernel
def pair_law(n, dt, a, o):
    """``pair_contact`` for contacts 0 … n − 1 of a batch: a, their inputs (``put_contact``); o,
    LAW_OUT rows of BATCH, its results. One loop whose every branch is a choice of numbers and
    whose rows lie at fixed distances, so the compiler runs it over several contacts at once in
    SIMD registers; each contact gets the numbers ``pair_contact`` alone gives, bit for bit."""
    for k in range(n):
        out = pair_contact(side_of(a, IN_I, k), side_of(a, IN_J, k), a[IN_SEP * BATCH + k],
                           a[(IN_SEP + 1) * BATCH + k], a[(IN_SEP + 2) * BATCH + k], a[(IN_SEP + 3) * BATCH + k],
                           dt, (a[IN_MAT * BATCH + k], a[(IN_MAT + 1) * BATCH + k], a[(IN_MAT + 2) * BATCH + k],
                                a[(IN_MAT + 3) * BATCH + k], a[(IN_MAT + 4) * BATCH + k]),
                           a[IN_HIST * BATCH + k], a[(IN_HIST + 1) * BATCH + k], a[(IN_HIST + 2) * BATCH + k],
                           a[(IN_HIST + 3) * BATCH + k])
        (o[k], o[BATCH + k], o[2 * BATCH + k], o[3 * BATCH + k], o[4 * BATCH + k], o[5 * BATCH + k],
         o[6 * BATCH + k], o[7 * BATCH + k], o[8 * BATCH + k], o[9 * BATCH + k], o[10 * BATCH + k],
         o[11 * BATCH + k], o[12 * BATCH + k], o[13 * BATCH + k], o[14 * BATCH + k], o[15 * BATCH + k],
         o[16 * BATCH + k]) = out


@lean_kernel
def apply_law(n, b, dt, a, o, tl, pj, m, overlap_limit, sbody, phist, pside, pentry, etouch, eslot, bforce,
              btorque, broll):
    """A batch's n contacts, the touching pairs b … b + n − 1 of tl (``touching_pairs``): the law
    over all of them (``pair_law``: inputs a, results o), then its results in their order: the
    largest overlap / smaller radius m so far, the spring and normal force into the pair's
    history, the force and torques added to the bodies in place or written to their sides'
    slots (compiled on its own, called once a batch). Returns (m, the first sphere i whose
    overlap exceeds ``overlap_limit``, where the batch stops, else −1)."""
    pair_law(n, dt, a, o)
    r = o.reshape((LAW_OUT, BATCH))              # by row and contact: one index check a contact
    for k in range(n):
        p, i = nonneg(tl[0, b + k]), tl[1, b + k]
        j = pj[p]
        delta, rmin = r[0, k], r[1, k]
        if delta > m * rmin:             # the division only for a new largest ratio
            m = delta / rmin
            if m > overlap_limit:
                return m, i
        fx, fy, fz, tix, tiy, tiz = r[2, k], r[3, k], r[4, k], r[5, k], r[6, k], r[7, k]
        tjx, tjy, tjz, roll_i, roll_j = r[8, k], r[9, k], r[10, k], r[11, k], r[12, k]
        if FRICTION:
            phist[p, 0], phist[p, 1], phist[p, 2] = r[13, k], r[14, k], r[15, k]
        phist[p, NORMAL_FORCE] = r[16, k]
        side_ = pside[p]
        if side_ & 1 == 0:
            add_to_body(body_of(sbody, i), fx, fy, fz, tix, tiy, tiz, roll_i, bforce, btorque, broll)
        else:
            e1 = pentry[p, 0]
            etouch[e1] = True
            eslot[e1, 0], eslot[e1, 1], eslot[e1, 2], eslot[e1, 3] = fx, fy, fz, tix
            eslot[e1, 4], eslot[e1, 5], eslot[e1, 6] = tiy, tiz, roll_i
        if side_ & 2 == 0:               # a − b is a + (−b): the same bits
            add_to_body(body_of(sbody, j), -fx, -fy, -fz, -tjx, -tjy, -tjz, roll_j, bforce, btorque, broll)
        else:
            e2 = pentry[p, 1]
            etouch[e2] = True
            eslot[e2, 0], eslot[e2, 1], eslot[e2, 2], eslot[e2, 3] = -fx, -fy, -fz, -tjx
            eslot[e2, 4], eslot[e2, 5], eslot[e2, 6] = -tjy, -tjz, roll_j
    return m, -1


@inline
def touching_pairs(c, spheres, pairs, asph, nsa, cfirst, pside, pentry, etouch, tl, length0, length1, length2,
                   per0, per1, per2):
    """The walk of ``pair_forces_chunk`` through the listed pairs of chunk c's active spheres:
    each pair that touches, in pair order, into tl (2 × the pair capacity: pair, sphere i) from
    the chunk's first pair on, without a jump on whether it touches (every pair is written to
    the next slot, which advances where it touches: the processor cannot guess that branch on
    a bed in disorder); the history of a pair come apart reset (``TOUCHED``); each side slot
    of a pair marked as not touching (``apply_law`` marks those that do); the box's lengths
    (m) and periodic axes as ``separation`` takes them. Returns the number of touching pairs."""
    sx, srad, sactive = spheres.x, spheres.radius, spheres.active
    sxf = sx.reshape(-1)
    pstart, pj, phist = pairs.start, pairs.j, pairs.history
    first = np.uint64(pstart[cfirst[c]])
    n = first                                        # unsigned: no negative-index check
    active = asph[:nsa]
    for ia in range(np.searchsorted(active, cfirst[c]), np.searchsorted(active, cfirst[c + 1])):
        i = nonneg(asph[ia])
        xi, yi, zi, ri, on = sx[i, 0], sx[i, 1], sx[i, 2], srad[i], sactive[i]
        for q in range(pstart[i], pstart[i + 1]):
            p = nonneg(q)
            j = nonneg(pj[p])
            side_ = pside[p]                         # one chunk: every side in place
            if side_ & 1:
                etouch[pentry[p, 0]] = False
            if side_ & 2:
                etouch[pentry[p, 1]] = False
            if not (on and sactive[j]):              # no force: its slots stay empty
                continue
            k = U3 * np.uint64(j)
            _, _, _, r2, rs = separation(xi, yi, zi, ri, sxf[k], sxf[k + U1], sxf[k + U2], srad[j], length0, length1,
                                         length2, per0, per1, per2)
            touch = r2 < rs * rs
            tl[0, n], tl[1, n] = p, i
            touched = np.uint8(touch) << np.uint8(2)  # TOUCHED where it touches
            if side_ > (touched | U8_SIDES):         # it touched at its last walk and is apart now
                if FRICTION:                         # (rare: a jump the processor guesses)
                    phist[p, 0], phist[p, 1], phist[p, 2] = 0.0, 0.0, 0.0
                phist[p, NORMAL_FORCE] = 0.0
            pside[p] = (side_ & U8_SIDES) | touched
            n += np.uint64(touch)
    return np.int64(n - first)


@inline
def put_batch(n, b, a, tl, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat, pj, phist, materials, length0,
              length1, length2, per0, per1, per2):
    """The inputs a (``put_contact``) of a batch's n contacts, the touching pairs b … b + n − 1
    of tl (``touching_pairs``): both spheres' states, their separation, materials and history."""
    estar, gstar, damp, mu, mur = materials.estar, materials.gstar, materials.damp, materials.mu, materials.mur
    for k in range(n):
        p, i = nonneg(tl[0, b + k]), nonneg(tl[1, b + k])
        j = nonneg(pj[p])
        si = sphere_state(i, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat)
        sj = sphere_state(j, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat)
        dx, dy, dz, r2, _ = separation(si[0], si[1], si[2], si[3], sj[0], sj[1], sj[2], sj[3], length0, length1,
                                       length2, per0, per1, per2)
        h0, h1, h2 = 0.0, 0.0, 0.0
        if FRICTION:
            h0, h1, h2 = phist[p, 0], phist[p, 1], phist[p, 2]
        put_contact(a, k, dx, dy, dz, r2, si, sj, pair_material(si[4], sj[4], estar, gstar, damp, mu, mur),
                    h0, h1, h2, phist[p, NORMAL_FORCE])


@lean_kernel
def pair_forces_chunk(c, dt, overlap_limit, bodies, spheres, pairs, materials, run, asph, nsa, cfirst, pside,
                      pentry, etouch, eslot, cmax, cover, law_in, law_out, tl):
    """``pair_forces`` for chunk c: its touching pairs listed (``touching_pairs``, into tl), then
    in batches of BATCH (row c of law_in and law_out) each batch's inputs gathered
    (``put_batch``), its law run at once and applied in pair order (``apply_law``)."""
    bx, bv, bw, bmass, bprev = bodies.x, bodies.v, bodies.w, bodies.mass, bodies.prev_force
    bforce, btorque, broll = bodies.force, bodies.torque, bodies.roll
    sx, srad, sbody, smat = spheres.x, spheres.radius, spheres.body, spheres.material
    pj, phist = pairs.j, pairs.history
    length0, length1, length2 = run.hi[0] - run.lo[0], run.hi[1] - run.lo[1], run.hi[2] - run.lo[2]
    per0, per1, per2 = run.periodic[0], run.periodic[1], run.periodic[2]
    a, o = law_in[c], law_out[c]
    nt = touching_pairs(c, spheres, pairs, asph, nsa, cfirst, pside, pentry, etouch, tl, length0, length1, length2,
                        per0, per1, per2)
    first = pairs.start[cfirst[c]]
    m = 0.0
    over = -1
    for b in range(first, first + nt, BATCH):
        n = min(BATCH, first + nt - b)
        put_batch(n, b, a, tl, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat, pj, phist, materials, length0,
                  length1, length2, per0, per1, per2)
        m, over = apply_law(n, b, dt, a, o, tl, pj, m, overlap_limit, sbody, phist, pside, pentry, etouch, eslot,
                            bforce, btorque, broll)
        if over >= 0:
            break
    cmax[c] = m
    cover[c] = over


@stage
def pair_forces(dt, overlap_limit, bodies, spheres, pairs, materials, run, asph, nsa, nchunks, cfirst,
                pside, pentry, etouch, eslot, cmax, cover, law_in, law_out, tl):
    """Stage 4: Hertz–Mindlin forces of the listed sphere pairs in contact, chunk by chunk (a
    parallel loop of ``pair_forces_chunk`` over the chunks of ``split_pairs``: its touching
    pairs listed, their law in batches, ``pair_law``; law_in, law_out, tl: ``law_scratch``):
    added in place to the bodies the chunk sums, the other sides written to their slots
    (``split_pairs``: etouch[e], whether the side touches; eslot[e]: the force, the torque and
    the rolling capacity on its body); the spring of a pair apart is reset. cmax[c]: the
    largest overlap / smaller radius in chunk c; cover[c]: the first sphere of chunk c whose
    overlap exceeds ``overlap_limit`` (the chunk stops there), else −1."""
    for c in prange(nchunks):                       # an int64 c: one compiled chunk for any loop
        pair_forces_chunk(np.int64(c), dt, overlap_limit, bodies, spheres, pairs, materials, run, asph, nsa, cfirst,
                          pside, pentry, etouch, eslot, cmax, cover, law_in, law_out, tl)


@inline
def spheres_of(first, b):
    """The spheres of body b, first to last + 1: without clumps, the body's own index."""
    return (first[b], first[b + 1]) if CLUMPS else (b, b + 1)


@inline
def wall_place(walls, w, t1):
    """Plane w at time t1 (s): a point of it (m), its velocity (m/s) and acceleration (m/s²),
    moved by its vibration."""
    px, py, pz = walls.point[w, 0], walls.point[w, 1], walls.point[w, 2]
    uvx, uvy, uvz, awx, awy, awz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if MOVING:
        om = walls.omega[w]
        sn = math.sin(om * t1)
        cs = om * math.cos(om * t1)
        ax, ay, az = walls.amplitude[w, 0], walls.amplitude[w, 1], walls.amplitude[w, 2]
        px += ax * sn
        py += ay * sn
        pz += az * sn
        uvx, uvy, uvz = ax * cs, ay * cs, az * cs
        k = -om * om * sn
        awx, awy, awz = ax * k, ay * k, az * k
    return px, py, pz, uvx, uvy, uvz, awx, awy, awz


@lean_kernel
def wall_places(walls, t1, place):
    """place[w]: plane w at time t1 (s), its point (m), velocity (m/s) and acceleration (m/s²)
    (``wall_place``)."""
    for w in range(walls.point.shape[0]):
        px, py, pz, uvx, uvy, uvz, awx, awy, awz = wall_place(walls, w, t1)
        place[w, 0], place[w, 1], place[w, 2], place[w, 3], place[w, 4], place[w, 5] = px, py, pz, uvx, uvy, uvz
        place[w, 6], place[w, 7], place[w, 8] = awx, awy, awz


@inline
def wall_gap(i, w, sx, place, wn):
    """Signed distance (m) of sphere i's centre from plane w at ``place[w]``."""
    return ((sx[i, 0] - place[w, 0]) * wn[w, 0] + (sx[i, 1] - place[w, 1]) * wn[w, 1]
            + (sx[i, 2] - place[w, 2]) * wn[w, 2])


#: a clump's centre farther from a plane than this times its bounding radius: no sphere of it
#: touches the plane (the margin covers the rounding of the distances)
CLEAR = 1.0 + 1e-6


@lean_kernel
def planes_touched(first, whist, wlast):
    """wlast[b, w] = whether a sphere of body b has a history on plane w (it touched it in the
    last step), for every body: where none has, ``body_forces_chunk`` may skip them."""
    for b in range(wlast.shape[0]):
        for w in range(wlast.shape[1]):
            wlast[b, w] = False
            for s in range(first[b], first[b + 1]):
                for k in range(whist.shape[2]):
                    if whist[s, w, k] != 0.0:
                        wlast[b, w] = True


@inline
def free_wire_slots(i, ids, row, nc, mids, mhist):
    """Free sphere i's history slots of the wires it no longer touches (``ids[row, :nc]``:
    those it touches now); a sphere that holds none (most) is seen in one pass over its row."""
    held = 0
    for sl in range(MAX_WIRE_CONTACTS):
        held |= mids[i, sl] >= 0
    if held == 0:
        return
    for sl in range(MAX_WIRE_CONTACTS):
        if mids[i, sl] >= 0:
            touched = False
            for c in range(nc):
                if ids[row, c] == mids[i, sl]:
                    touched = True
            if not touched:
                mids[i, sl] = -1
                for k in range(mhist.shape[2]):
                    mhist[i, sl, k] = 0.0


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


@lean_kernel
def body_forces_chunk(c, t1, dt, gx, gy, gz, mux, muy, muz, mvx, mvy, mvz, bodies, spheres, walls, mesh,
                      materials, abody, na, nchunks, bstart, etouch, eslot, place, wlast, cid, cgeo, ctop, finite,
                      law_in, law_out, wl_, kick):
    """``body_forces`` for the c-th of ``nchunks`` runs of the active bodies (scratch row c of
    cid, cgeo); ctop[c]: its largest overlap / radius on a plane and on a wire, and how many of
    its bodies' velocities are no longer finite (finite[b]: whether body b's are)."""
    bx, bv, bw, bmass, bstate, bland = bodies.x, bodies.v, bodies.w, bodies.mass, bodies.state, bodies.landing
    bprev, bbound = bodies.prev_force, bodies.bound
    bforce, btorque, broll = bodies.force, bodies.torque, bodies.roll
    first, sx, srad, sbody, smat, sactive = (spheres.first, spheres.x, spheres.radius, spheres.body,
                                             spheres.material, spheres.active)
    estar, gstar, damp, mu, mur = materials.estar, materials.gstar, materials.damp, materials.mu, materials.mur
    whist, wmat, wn = walls.history, walls.material, walls.normal
    mids, mhist, mmat = mesh.ids, mesh.history, mesh.material
    org, tan, nrm, length, par = mesh.origin, mesh.tangent, mesh.normal, mesh.length, mesh.par
    nw = place.shape[0]
    om2 = mesh.motion[MOTION_OMEGA] ** 2 if MESH else 0.0      # the screen's acceleration: −ω² u
    screen = (mvx, mvy, mvz, gx + om2 * mux, gy + om2 * muy, gz + om2 * muz)
    a, o, wl = law_in[c], law_out[c], wl_[c]
    nq = 0                                           # plane contacts waiting in the batch
    wtop = 0.0
    mtop = 0.0
    bad = 0
    for ia in range((c * na) // nchunks, ((c + 1) * na) // nchunks):
        b = abody[ia]
        if bstate[b] != ACTIVE:
            continue
        s0, s1 = spheres_of(first, b)
        if PAIRS:                                    # no pair side in a slot in one chunk
            for e in range(bstart[b], bstart[b + 1]):
                if etouch[e]:
                    add_to_body(b, eslot[e, 0], eslot[e, 1], eslot[e, 2], eslot[e, 3], eslot[e, 4], eslot[e, 5],
                                eslot[e, 6], bforce, btorque, broll)
        if WALLS:
            for w in range(nw):
                if CLUMPS:               # a clump off the plane that touched it at no sphere last step
                    if not wlast[b, w] and abs(wall_gap(b, w, bx, place, wn)) > bbound[b] * CLEAR:
                        continue
                    wlast[b, w] = False
                for s in range(s0, s1):
                    if not sactive[s]:
                        continue
                    rad = srad[s]
                    d = wall_gap(s, w, sx, place, wn)
                    if d >= rad or d <= -rad:
                        if FRICTION:
                            whist[s, w, 0], whist[s, w, 1], whist[s, w, 2] = 0.0, 0.0, 0.0
                        whist[s, w, NORMAL_FORCE] = 0.0
                        continue
                    delta = rad - d
                    wtop = max(wtop, delta / rad)
                    if CLUMPS:
                        wlast[b, w] = True
                    h0, h1, h2 = 0.0, 0.0, 0.0
                    if FRICTION:
                        h0, h1, h2 = whist[s, w, 0], whist[s, w, 1], whist[s, w, 2]
                    st = sphere_state(s, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat)
                    put_plane(a, nonneg(nq), st, wn[w, 0], wn[w, 1], wn[w, 2], delta, d,
                              (place[w, 3], place[w, 4], place[w, 5], gx - place[w, 6], gy - place[w, 7],
                               gz - place[w, 8]), pair_material(st[4], wmat[w], estar, gstar, damp, mu, mur),
                              h0, h1, h2, whist[s, w, NORMAL_FORCE])
                    wl[nonneg(nq)], wl[BATCH + nonneg(nq)] = s, w
                    nq += 1
                    if nq == BATCH:
                        plane_batch(nq, dt, a, o, wl, sbody, whist, bforce, btorque, broll)
                        nq = 0
        if MESH:
            if nq > 0 and body_of(sbody, wl[nq - 1]) == b:    # its planes' forces before its wires'
                plane_batch(nq, dt, a, o, wl, sbody, whist, bforce, btorque, broll)
                nq = 0
            # a clump far from the deck: no sphere of it can touch a wire (``near_deck``)
            near = not CLUMPS or near_deck(bx[b, 0] - mux, bx[b, 1] - muy, bx[b, 2] - muz,
                                           bbound[b] + par[WIRE_R], org, tan, nrm, length)
            for s in range(s0, s1):
                if not sactive[s]:
                    continue
                nc = 0
                if near:
                    nc = wire_contacts(sx[s, 0] - mux, sx[s, 1] - muy, sx[s, 2] - muz, srad[s], org, tan,
                                       nrm, length, par, cid, cgeo, c)
                if nc > 0 and math.isnan(bland[b]):
                    bland[b] = t1
                free_wire_slots(s, cid, c, nc, mids, mhist)
                for k in range(nc):
                    delta = cgeo[c, k, 3]
                    mtop = max(mtop, delta / srad[s])
                    sl_ = wire_slot(s, cid[c, k], mids)
                    h0, h1, h2 = 0.0, 0.0, 0.0
                    if FRICTION:
                        h0, h1, h2 = mhist[s, sl_, 0], mhist[s, sl_, 1], mhist[s, sl_, 2]
                    st = sphere_state(s, bx, bv, bw, bmass, bprev, sx, srad, sbody, smat)
                    fx, fy, fz, tx, ty, tz, roll, hx, hy, hz, fnt = flat_force(
                        st, cgeo[c, k, 0], cgeo[c, k, 1], cgeo[c, k, 2], delta, cgeo[c, k, 4], screen,
                        pair_material(st[4], mmat, estar, gstar, damp, mu, mur), h0, h1, h2,
                        mhist[s, sl_, NORMAL_FORCE], dt)
                    if FRICTION:
                        mhist[s, sl_, 0], mhist[s, sl_, 1], mhist[s, sl_, 2] = hx, hy, hz
                    mhist[s, sl_, NORMAL_FORCE] = fnt
                    add_to_body(b, fx, fy, fz, tx, ty, tz, roll, bforce, btorque, broll)
    if WALLS and nq > 0:
        plane_batch(nq, dt, a, o, wl, sbody, whist, bforce, btorque, broll)
    # every force is in: the second half kicks, where asked, in a loop of their own over the
    # run's bodies (``kick_flat``: a body's kick waits on its forces, a chain of divisions and a
    # square root; fused into the loop above, it held up the next body's forces; the same bits)
    if kick:
        rows = flat_rows(bodies)
        ia, a1 = (c * na) // nchunks, ((c + 1) * na) // nchunks
        while ia < a1:
            b0, b1, ia = body_run(abody, ia, a1)
            for b in range(b0, b1):
                bad += kick_checked(b, 0.5 * dt, gx, gy, gz, bstate, bmass, broll, rows, finite)
    ctop[c, 0], ctop[c, 1], ctop[c, 2] = wtop, mtop, bad


@stage
def body_forces(t1, dt, gx, gy, gz, mux, muy, muz, mvx, mvy, mvz, bodies, spheres, walls, mesh, materials,
                abody, na, nchunks, bstart, etouch, eslot, place, wlast, cid, cgeo, ctop, finite, law_in, law_out,
                wl, kick):
    """Stage 5, per body (a parallel loop of ``body_forces_chunk`` over ``nchunks`` runs of the
    active bodies): added in place to the pair forces the chunks added, the pair sides in slots
    (ascending pair order, ``split_pairs``), then the planes' forces (at ``place``; plane by
    plane, sphere by sphere), then the wires' (the screen displaced by mu, moving at mv; sphere
    by sphere, contact by contact): every force in the order of one chunk and one thread; then,
    where ``kick`` (a call's last step), the body's second half kick (at the other steps the
    next step's ``move`` gives it, in its pass over the bodies). The first touch of a wire sets
    the body's landing time; the history of a plane or wire no longer touched is reset or
    freed. g: gravity (m/s²). Returns the largest overlap / radius on a plane and on a wire,
    and whether a body's velocity or angular velocity is no longer finite
    (``first_not_finite``); cid, cgeo, ctop: scratch, a row per run; finite: scratch per active
    body; law_in, law_out, wl: ``law_scratch``. With clumps, wlast[b, w] (``planes_touched``):
    whether a sphere of body b touched plane w in the last step; a clump that did not, whose
    centre is farther from the plane than its bounding radius, skips its spheres there (none
    of them touches it, and their histories are zero already: the same bits)."""
    for c in prange(nchunks):                       # an int64 c: one compiled chunk for any loop
        body_forces_chunk(np.int64(c), t1, dt, gx, gy, gz, mux, muy, muz, mvx, mvy, mvz, bodies, spheres, walls,
                          mesh, materials, abody, na, nchunks, bstart, etouch, eslot, place, wlast, cid, cgeo, ctop,
                          finite, law_in, law_out, wl, kick)
    wtop = mtop = 0.0
    bad = 0.0
    for c in range(nchunks):
        wtop, mtop, bad = max(wtop, ctop[c, 0]), max(mtop, ctop[c, 1]), bad + ctop[c, 2]
    return wtop, mtop, bad > 0.0


@lean_kernel
def first_wall_over(limit, spheres, place, wn, asph, nsa):
    """The first active sphere, plane by plane and sphere by sphere (the order of the serial
    sums), whose overlap with a plane exceeds ``limit`` of its radius, and that ratio."""
    sx, srad, sactive = spheres.x, spheres.radius, spheres.active
    for w in range(place.shape[0]):
        for ia in range(nsa):
            i = asph[ia]
            d = wall_gap(i, w, sx, place, wn)
            if sactive[i] and -srad[i] < d < srad[i] and (srad[i] - d) / srad[i] > limit:
                return i, (srad[i] - d) / srad[i]
    return -1, 0.0


@lean_kernel
def first_wire_over(limit, mux, muy, muz, spheres, mesh, asph, nsa, ids, geo):
    """The first active sphere (contact by contact) whose overlap with a wire of the screen
    displaced by mu exceeds ``limit`` of its radius, and that ratio; ids, geo: scratch (row 0)."""
    sx, srad, sactive = spheres.x, spheres.radius, spheres.active
    for ia in range(nsa):
        i = asph[ia]
        if not sactive[i]:
            continue
        nc = wire_contacts(sx[i, 0] - mux, sx[i, 1] - muy, sx[i, 2] - muz, srad[i], mesh.origin,
                           mesh.tangent, mesh.normal, mesh.length, mesh.par, ids, geo, 0)
        for c in range(nc):
            if geo[0, c, 3] / srad[i] > limit:
                return i, geo[0, c, 3] / srad[i]
    return -1, 0.0


@lean_kernel
def first_not_finite(abody, na, finite):
    """The first active body (in the order of ``abody``) whose velocity or angular velocity
    the second half kick (``body_forces`` or ``move``) found no longer finite, else −1."""
    for ia in range(na):
        if not finite[abody[ia]]:
            return abody[ia]
    return -1


@kernel
def advance(nsteps, t0, dt, resume, skin, overlap_limit, threads, bodies, spheres, pairs, walls, mesh,
            materials, run):
    """Advance ``nsteps`` steps of ``dt`` (s) from time ``t0`` (s) on ``threads`` threads (the
    threaded copy; the serial copy takes 1); the records are those of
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
    # the pair list's chunks (split_pairs) and the runs of bodies of body_forces: one per thread
    nchunks = np.int64(max(1, threads) if PARALLEL else 1)     # not a literal: one compiled chunk for both copies
    cfirst, cmax, cover = np.empty(nchunks + 1, np.int64), np.empty(nchunks), np.empty(nchunks, np.int64)
    low, bstart = np.empty(nb, np.int64), np.empty(nb + 1, np.int64)
    pside, pentry = np.empty(cap, np.uint8), np.empty((cap, 2), np.int64)
    etouch, eslot = np.zeros(2 * cap, np.bool_), np.empty((2 * cap, 7))
    place = np.empty((nw, 9))
    wlast = np.zeros((nb if CLUMPS and WALLS else 0, nw), np.bool_)
    if CLUMPS and WALLS:
        planes_touched(spheres.first, walls.history, wlast)
    rot = np.empty((nchunks, ROT_ROWS, nb if CLUMPS else 0))
    rbody = np.empty((nchunks, nb if CLUMPS else 0), np.int64)
    cid, cgeo = np.empty((nchunks, MAX_WIRE_CONTACTS), np.int64), np.empty((nchunks, MAX_WIRE_CONTACTS, 5))
    ctop = np.empty((nchunks, 3))
    law_in, law_out, tl, wl = law_scratch(nchunks, cap)
    split_pairs(spheres.body, pairs.start, pairs.j, nb, nchunks, cfirst, low, pside, pentry, bstart)
    for step in range(nsteps):
        t1 = t0 + (step + 1) * dt
        if MESH:
            mux, muy, muz, mvx, mvy, mvz = screen_motion(mesh, t1)
        moved = False
        if not (resume and step == 0):
            # the last step's second half kick is owed here, except at a call's first step
            changed, moved, bad = move(t1, dt, gx, gy, gz, mux, muy, muz, skin, bodies, spheres, mesh, run, abody,
                                       na, nchunks, rot, rbody, step > 0, finite)
            if bad:                      # the last step's velocities are not finite
                return NAN, first_not_finite(abody, na, finite), step - 1, max_ratio
            if FEED:
                changed = release(step, t1, bodies, spheres, run) or changed
            if changed:                  # bodies left or joined: the active lists again
                na, nsa = active_lists(bodies, spheres, abody, asph)
        if PAIRS:
            if moved or run.counters[REBUILD] != 0:
                status, needed = neighbour_list(skin, bodies, spheres, pairs, run)
                if status != OK:
                    return status, needed, step, max_ratio
                split_pairs(spheres.body, pairs.start, pairs.j, nb, nchunks, cfirst, low, pside, pentry,
                            bstart)
            pair_forces(dt, overlap_limit, bodies, spheres, pairs, materials, run, asph, nsa, nchunks, cfirst,
                        pside, pentry, etouch, eslot, cmax, cover, law_in, law_out, tl)
            for c in range(nchunks):
                if cover[c] >= 0:
                    return OVERLAP, cover[c], step, cmax[c]
                max_ratio = max(max_ratio, cmax[c])
        if WALLS:
            wall_places(walls, t1, place)
        wtop, mtop, bad = body_forces(t1, dt, gx, gy, gz, mux, muy, muz, mvx, mvy, mvz, bodies, spheres, walls,
                                      mesh, materials, abody, na, nchunks, bstart, etouch, eslot, place, wlast, cid,
                                      cgeo, ctop, finite, law_in, law_out, wl, step == nsteps - 1)
        if WALLS:
            if wtop > overlap_limit:
                i, r = first_wall_over(overlap_limit, spheres, place, walls.normal, asph, nsa)
                return OVERLAP, i, step, r
            max_ratio = max(max_ratio, wtop)
        if MESH:
            if mtop > overlap_limit:
                i, r = first_wire_over(overlap_limit, mux, muy, muz, spheres, mesh, asph, nsa, cid, cgeo)
                return OVERLAP, i, step, r
            max_ratio = max(max_ratio, mtop)
        if bad:
            return NAN, first_not_finite(abody, na, finite), step, max_ratio
    return OK, -1, nsteps, max_ratio
