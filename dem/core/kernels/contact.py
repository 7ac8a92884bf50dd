"""Hertz–Mindlin no-slip contact law (Eqs. 3–8), one contact at a time, vectors as scalars.

Units: m, m/s, N, kg, Pa. ``damp`` is 2√(5/6)|β| of the pair's restitution."""
import math

from .jit import inline


@inline
def normal_force(delta, vn, r_eff, m_eff, e_star, damp, h=0.0, a_other=0.0):
    """Return (F_n Hertz, F_n + F_dn) in N for overlap ``delta`` and normal velocity ``vn``
    (negative on approach). F_n = 4/3 E*√R* δ^(3/2) (Eq. 3), S_n = 2E*√(R*δ),
    F_dn = −damp √(S_n m*) u (Eq. 4); the sum is not clipped at zero.

    h = 0: u = v_n. h > 0 (the half step, s, in the integrator, where v_n is the half-step
    velocity): u is the normal velocity at the end of the step, implicit in this contact's own
    damping and explicit in everything else, u = (v_n + h (F_n/m* + a_other))/(1 + h γ/m*)
    with γ = damp √(S_n m*) and ``a_other`` (m/s²) the normal relative acceleration that the
    other forces give (gravity, the other contacts, a moving wall's own acceleration; from the
    last step). With a_other the damping of a contact at rest is zero, so the elastic force
    alone carries a static load; in a binary impact a_other = 0."""
    sq = math.sqrt(r_eff * delta)
    fn = (4.0 / 3.0) * e_star * sq * delta
    inv_m = 1.0 / m_eff
    gamma = damp * math.sqrt(2.0 * e_star * sq * m_eff)
    u = (vn + h * (fn * inv_m + a_other)) / (1.0 + h * gamma * inv_m)
    return fn, fn - gamma * u


@inline
def tangential_force(hx, hy, hz, nx, ny, nz, vtx, vty, vtz, delta, r_eff, m_eff, g_star, damp,
                     mu, fn, dt):
    """Return the tangential force (fx, fy, fz) in N and the new spring (hx, hy, hz) in m.

    The spring δ_t is turned into the current tangent plane keeping its length, advanced by
    v_t dt; F = −S_t δ_t − damp √(S_t m*) v_t (Eqs. 5, 6) with S_t = 8G*√(R*δ); if |F| > μ F_n
    the force is capped and the spring shortened to carry exactly the capped force."""
    hn = hx * nx + hy * ny + hz * nz
    px, py, pz = hx - hn * nx, hy - hn * ny, hz - hn * nz
    lp2 = px * px + py * py + pz * pz
    if lp2 > 0.0:
        s = math.sqrt((hx * hx + hy * hy + hz * hz) / lp2)
        px, py, pz = px * s, py * s, pz * s
    px += vtx * dt
    py += vty * dt
    pz += vtz * dt
    s_t = 8.0 * g_star * math.sqrt(r_eff * delta)
    gt = damp * math.sqrt(s_t * m_eff)
    fx = -s_t * px - gt * vtx
    fy = -s_t * py - gt * vty
    fz = -s_t * pz - gt * vtz
    f2 = fx * fx + fy * fy + fz * fz
    cap = mu * fn
    if f2 > cap * cap:
        k = cap / math.sqrt(f2)
        fx, fy, fz = fx * k, fy * k, fz * k
        back = -1.0 / s_t
        px, py, pz = fx * back, fy * back, fz * back
    return fx, fy, fz, px, py, pz


@inline
def hertz_mindlin(delta, nx, ny, nz, vx, vy, vz, r_eff, m_eff, e_star, g_star, damp, mu,
                  friction, hx, hy, hz, dt, a_other):
    """Total contact force on the first body (N) and the new tangential spring (m), for unit
    normal n towards it and relative contact velocity v (m/s): Eqs. 3–6 with the normal
    damping implicit over the half step (``a_other``: ``normal_force``); without ``friction``
    the spring stays zero. Returns (F_n Hertz, F_n + F_dn, fx, fy, fz, hx, hy, hz)."""
    vn = vx * nx + vy * ny + vz * nz
    fn, fnt = normal_force(delta, vn, r_eff, m_eff, e_star, damp, 0.5 * dt, a_other)
    fx, fy, fz = fnt * nx, fnt * ny, fnt * nz
    if friction:
        tx, ty, tz, hx, hy, hz = tangential_force(
            hx, hy, hz, nx, ny, nz, vx - vn * nx, vy - vn * ny, vz - vn * nz, delta, r_eff,
            m_eff, g_star, damp, mu, fn, dt)
        fx += tx
        fy += ty
        fz += tz
    return fn, fnt, fx, fy, fz, hx, hy, hz
