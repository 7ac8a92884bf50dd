"""Rigid-body helpers for clumps on scalars: quaternions (w, x, y, z) body → world, principal
moments of inertia (i0, i1, i2, kg m²). Scalars in, scalars out: a helper that the step's loops
inline takes no arrays (numba would count references to every array argument at every call)."""
import math

from .jit import inline


@inline
def turn(w, x, y, z, vx, vy, vz):
    """v rotated by the unit quaternion (w, x, y, z): v + w t + u × t with t = 2 u × v (its
    conjugate, (w, −x, −y, −z), rotates from the world into the body frame)."""
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


@inline
def inverse_inertia_apply(qw, qx, qy, qz, i0, i1, i2, lx, ly, lz):
    """ω = I_world⁻¹ L for principal moments (i0, i1, i2) and orientation q."""
    bx, by, bz = turn(qw, -qx, -qy, -qz, lx, ly, lz)
    return turn(qw, qx, qy, qz, bx / i0, by / i1, bz / i2)


@inline
def inertia_apply(qw, qx, qy, qz, i0, i1, i2, wx, wy, wz):
    """L = I_world ω."""
    bx, by, bz = turn(qw, -qx, -qy, -qz, wx, wy, wz)
    return turn(qw, qx, qy, qz, bx * i0, by * i1, bz * i2)


#: the largest angle a = |ω| h/2 (rad) that ``turn_series`` is used for: its first omitted
#: terms, a¹⁰/11! (of sin a / a) and a¹⁰/10! (of cos a), are then below 3e-17, a quarter of the
#: unit roundoff. A step turns a particle by far less (|ω| dt/2 is about 1e-4 on the screen).
SERIES_ANGLE = 0.1


@inline
def turn_series(w2, h):
    """(sin(a)/|ω| in s, cos(a)) for a = |ω| h/2, given |ω|² = w2 (rad²/s²) and h (s): the
    Taylor series of sin a / a and cos a to a⁸ in Horner form, with no square root and no libm
    call (exact to the unit roundoff for a ≤ SERIES_ANGLE; ``turn_exact`` beyond)."""
    a2 = 0.25 * w2 * h * h
    sinc = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0)))
    cos = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0)))
    return 0.5 * h * sinc, cos


@inline
def turn_exact(w2, h):
    """``turn_series``'s numbers by sin and cos, for any angle (w2 > 0)."""
    wn = math.sqrt(w2)
    a = 0.5 * wn * h
    return math.sin(a) / wn, math.cos(a)


@inline
def spin_by(qw, qx, qy, qz, wx, wy, wz, s, c):
    """exp(h ω/2) ⊗ q, normalised: q turned by the world angular velocity ω (rad/s) for a time
    h (s), given s = sin(|ω| h/2)/|ω| (s) and c = cos(|ω| h/2) (``turn_series``, computed apart
    so that the loops of the midpoint rotation, ``dem.core.kernels.step.rotate``, call no
    function)."""
    rw, rx, ry, rz = c, s * wx, s * wy, s * wz
    ow = rw * qw - rx * qx - ry * qy - rz * qz
    ox = rw * qx + rx * qw + ry * qz - rz * qy
    oy = rw * qy - rx * qz + ry * qw + rz * qx
    oz = rw * qz + rx * qy - ry * qx + rz * qw
    n = 1.0 / math.sqrt(ow * ow + ox * ox + oy * oy + oz * oz)
    return ow * n, ox * n, oy * n, oz * n
