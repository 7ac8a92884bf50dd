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
def spin(qw, qx, qy, qz, wx, wy, wz, h):
    """exp(h ω/2) ⊗ q, normalised: q turned by the world angular velocity ω for time h (s)."""
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    a = 0.5 * wn * h
    if wn > 0.0:
        s = math.sin(a) / wn
        c = math.cos(a)
    else:
        s, c = 0.5 * h, 1.0
    rw, rx, ry, rz = c, s * wx, s * wy, s * wz
    ow = rw * qw - rx * qx - ry * qy - rz * qz
    ox = rw * qx + rx * qw + ry * qz - rz * qy
    oy = rw * qy - rx * qz + ry * qw + rz * qx
    oz = rw * qz + rx * qy - ry * qx + rz * qw
    n = math.sqrt(ow * ow + ox * ox + oy * oy + oz * oz)
    return ow / n, ox / n, oy / n, oz / n


@inline
def midpoint_rotation(qw, qx, qy, qz, i0, i1, i2, wx, wy, wz, dt):
    """Second-order (midpoint) update of q over dt (s) at constant angular momentum; returns
    the new q (4) and the new world angular velocity (3)."""
    lx, ly, lz = inertia_apply(qw, qx, qy, qz, i0, i1, i2, wx, wy, wz)
    hw, hx, hy, hz = spin(qw, qx, qy, qz, wx, wy, wz, 0.5 * dt)
    mx, my, mz = inverse_inertia_apply(hw, hx, hy, hz, i0, i1, i2, lx, ly, lz)
    nw, nx, ny, nz = spin(qw, qx, qy, qz, mx, my, mz, dt)
    ox, oy, oz = inverse_inertia_apply(nw, nx, ny, nz, i0, i1, i2, lx, ly, lz)
    return nw, nx, ny, nz, ox, oy, oz
