"""Rigid-body helpers for clumps: quaternions (w, x, y, z) body → world, inertia in the world."""
import math

from .jit import inline


@inline
def _turn(w, x, y, z, vx, vy, vz):
    """v rotated by the unit quaternion (w, x, y, z): v + w t + u × t with t = 2 u × v."""
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


@inline
def rotate(q, vx, vy, vz):
    """Rotate the body-frame vector v by the unit quaternion q (4,) into the world frame."""
    return _turn(q[0], q[1], q[2], q[3], vx, vy, vz)


@inline
def unrotate(q, vx, vy, vz):
    """World-frame vector into the body frame (rotation by the conjugate of q)."""
    return _turn(q[0], -q[1], -q[2], -q[3], vx, vy, vz)


@inline
def inverse_inertia_apply(q, inertia, lx, ly, lz):
    """ω = I_world⁻¹ L for principal moments ``inertia`` (3,) (kg m²) and orientation q."""
    bx, by, bz = unrotate(q, lx, ly, lz)
    return rotate(q, bx / inertia[0], by / inertia[1], bz / inertia[2])


@inline
def inertia_apply(q, inertia, wx, wy, wz):
    """L = I_world ω."""
    bx, by, bz = unrotate(q, wx, wy, wz)
    return rotate(q, bx * inertia[0], by * inertia[1], bz * inertia[2])


@inline
def spin(q, wx, wy, wz, h, out):
    """out = exp(h ω/2) ⊗ q, normalised: q turned by the world angular velocity ω for time h."""
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    a = 0.5 * wn * h
    if wn > 0.0:
        s = math.sin(a) / wn
        c = math.cos(a)
    else:
        s, c = 0.5 * h, 1.0
    rw, rx, ry, rz = c, s * wx, s * wy, s * wz
    w, x, y, z = q[0], q[1], q[2], q[3]
    ow = rw * w - rx * x - ry * y - rz * z
    ox = rw * x + rx * w + ry * z - rz * y
    oy = rw * y - rx * z + ry * w + rz * x
    oz = rw * z + rx * y - ry * x + rz * w
    n = math.sqrt(ow * ow + ox * ox + oy * oy + oz * oz)
    out[0], out[1], out[2], out[3] = ow / n, ox / n, oy / n, oz / n


@inline
def midpoint_rotation(q, inertia, wx, wy, wz, dt, scratch):
    """Second-order (midpoint) update of q (in place) over dt at constant angular momentum;
    returns the new world angular velocity."""
    lx, ly, lz = inertia_apply(q, inertia, wx, wy, wz)
    spin(q, wx, wy, wz, 0.5 * dt, scratch)
    mx, my, mz = inverse_inertia_apply(scratch, inertia, lx, ly, lz)
    spin(q, mx, my, mz, dt, scratch)
    q[0], q[1], q[2], q[3] = scratch[0], scratch[1], scratch[2], scratch[3]
    return inverse_inertia_apply(q, inertia, lx, ly, lz)
