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


@inline
def spin_by(qw, qx, qy, qz, wx, wy, wz, wn, sn, cs, h):
    """exp(h ω/2) ⊗ q, normalised: q turned by the world angular velocity ω (|ω| = wn, rad/s)
    for time h (s), given sn = sin(wn h / 2) and cs = cos(wn h / 2) (computed apart, so that
    the loops of the midpoint rotation, ``dem.core.kernels.step.rotate``, call no function)."""
    if wn > 0.0:
        s = sn / wn
        c = cs
    else:
        s, c = 0.5 * h, 1.0
    rw, rx, ry, rz = c, s * wx, s * wy, s * wz
    ow = rw * qw - rx * qx - ry * qy - rz * qz
    ox = rw * qx + rx * qw + ry * qz - rz * qy
    oy = rw * qy - rx * qz + ry * qw + rz * qx
    oz = rw * qz + rx * qy - ry * qx + rz * qw
    n = math.sqrt(ow * ow + ox * ox + oy * oy + oz * oz)
    return ow / n, ox / n, oy / n, oz / n
