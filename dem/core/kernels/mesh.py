"""Woven-wire mesh: analytic contact with the nearest wires, and product classification.

Panel k: origin o_k, unit tangent t_k (down the slope), unit normal n_k (up), slope length
L_k; y runs across. Wires across the width lie at s = s0 + j·pitch (0 ≤ s ≤ L_k), wires along
the slope at y = y0 + i·pitch (with rounded ends at s = 0 and L_k, so the contact is
continuous across a joint); all have radius ``wire_r`` and axes in the panel plane.
``par`` = [pitch, wire_r, width, periodic_y (0/1), s0, y0, discharge_x]."""
import math

from .jit import inline

MAX_WIRE_CONTACTS = 8
PITCH, WIRE_R, WIDTH, PERIODIC_Y, S0, Y0, DISCHARGE = range(7)


@inline
def wire_contacts(qx, qy, qz, r, org, tan, nrm, length, par, out_id, out_geo, row):
    """Wires touched by a sphere of radius r (m) at screen-frame position q (m).

    Writes for each contact an id (panel, family, index) to out_id[row] and
    (n_x, n_y, n_z, overlap, arm) to out_geo[row]: n the unit normal from the wire axis to the
    sphere centre, arm the distance (m) from the centre to the contact point. Returns the
    number of contacts (at most MAX_WIRE_CONTACTS)."""
    pitch, wr = par[PITCH], par[WIRE_R]
    reach = r + wr
    count = 0
    for k in range(org.shape[0]):
        dx = qx - org[k, 0]
        if dx < -reach or dx > length[k] * tan[k, 0] + reach:
            continue                     # beyond the panel's ends in x: no wire of it within reach
        dy, dz = qy - org[k, 1], qz - org[k, 2]
        zeta = dx * nrm[k, 0] + dy * nrm[k, 1] + dz * nrm[k, 2]
        if zeta >= reach or zeta <= -reach:
            continue
        s = dx * tan[k, 0] + dy * tan[k, 1] + dz * tan[k, 2]
        if s < -reach or s > length[k] + reach:
            continue
        # wires across the width (axis along y), at s = s0 + j·pitch
        j0 = int(math.floor((s - par[S0]) / pitch))
        for j in range(j0, j0 + 2):
            sw = par[S0] + j * pitch
            if sw < 0.0 or sw > length[k]:
                continue
            ds = s - sw
            d2 = ds * ds + zeta * zeta
            if d2 < reach * reach and count < MAX_WIRE_CONTACTS:
                d = math.sqrt(d2)
                if d > 1e-12:
                    inv = 1.0 / d
                    out_geo[row, count, 0] = (ds * tan[k, 0] + zeta * nrm[k, 0]) * inv
                    out_geo[row, count, 1] = (ds * tan[k, 1] + zeta * nrm[k, 1]) * inv
                    out_geo[row, count, 2] = (ds * tan[k, 2] + zeta * nrm[k, 2]) * inv
                else:
                    out_geo[row, count, 0], out_geo[row, count, 1], out_geo[row, count, 2] = nrm[k, 0], nrm[k, 1], nrm[k, 2]
                out_geo[row, count, 3] = reach - d
                out_geo[row, count, 4] = d - wr
                out_id[row, count] = (k * 2) * 1_000_000 + j + 1000
                count += 1
        # wires along the slope (axis along t), at y = y0 + i·pitch, from s = 0 to L_k with
        # rounded ends: beyond an end the nearest point is the end of the axis
        sc = min(max(s, 0.0), length[k])
        ds = s - sc
        i0 = int(math.floor((qy - par[Y0]) / pitch))
        for i in range(i0, i0 + 2):
            yw = par[Y0] + i * pitch
            if par[PERIODIC_Y] == 0.0 and (yw < 0.0 or yw > par[WIDTH]):
                continue
            dyw = qy - yw
            d2 = ds * ds + dyw * dyw + zeta * zeta
            if d2 < reach * reach and count < MAX_WIRE_CONTACTS:
                d = math.sqrt(d2)
                if d > 1e-12:
                    inv = 1.0 / d
                    out_geo[row, count, 0] = (ds * tan[k, 0] + zeta * nrm[k, 0]) * inv
                    out_geo[row, count, 1] = (ds * tan[k, 1] + dyw + zeta * nrm[k, 1]) * inv
                    out_geo[row, count, 2] = (ds * tan[k, 2] + zeta * nrm[k, 2]) * inv
                else:
                    out_geo[row, count, 0], out_geo[row, count, 1], out_geo[row, count, 2] = nrm[k, 0], nrm[k, 1], nrm[k, 2]
                out_geo[row, count, 3] = reach - d
                out_geo[row, count, 4] = d - wr
                out_id[row, count] = (k * 2 + 1) * 1_000_000 + i + 1000
                count += 1
    return count


@inline
def near_deck(qx, qy, qz, reach, org, tan, nrm, length):
    """Whether a point at screen-frame position q (m) lies within ``reach`` (m) of some panel's
    plane inside that panel's ends in x: where it does not, no sphere within ``reach`` − the
    wire radius of q can touch a wire (the test ``wire_contacts`` makes for each sphere, once
    for a whole clump)."""
    for k in range(org.shape[0]):
        dx = qx - org[k, 0]
        if dx < -reach or dx > length[k] * tan[k, 0] + reach:
            continue
        zeta = dx * nrm[k, 0] + (qy - org[k, 1]) * nrm[k, 1] + (qz - org[k, 2]) * nrm[k, 2]
        if -reach < zeta < reach:
            return True
    return False


@inline
def classify(qx, qy, qz, bound_r, org, tan, nrm, length, discharge_x, wire_r):
    """Fate of a particle at screen-frame centre q (m) with bounding radius ``bound_r`` (m):
    (0, −1) on the screen, (1, k) undersize of panel k (centre below panel k's mesh plane by
    more than its radius plus a wire diameter), (2, −1) oversize (past the discharge end)."""
    if qx > discharge_x:
        return 2, -1
    for k in range(org.shape[0]):
        x_end = org[k, 0] + length[k] * tan[k, 0]
        if qx >= org[k, 0] and (qx <= x_end or k == org.shape[0] - 1):
            zeta = ((qx - org[k, 0]) * nrm[k, 0] + (qy - org[k, 1]) * nrm[k, 1]
                    + (qz - org[k, 2]) * nrm[k, 2])
            if zeta < -(bound_r + 2.0 * wire_r):
                return 1, k
            return 0, -1
    return 0, -1
