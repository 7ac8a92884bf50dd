"""Cell grid and Verlet pair list with per-contact history carried across rebuilds."""
import math

import numpy as np
from .jit import inline, kernel


@inline
def min_image(d, length, periodic):
    """Shortest periodic image of the separation d along one axis of ``length`` (m).

    A separation under 0.49 ``length`` is its own shortest image: it is returned as it is,
    without the division (the same number the division would give, d − length · 0 = d)."""
    if periodic and not abs(d) < 0.49 * length:
        d -= length * math.floor(d / length + 0.5)
    return d


@inline
def neighbour_cell(base, a, n, periodic):
    """The a-th neighbour cell index along one axis of n cells, or −1 when outside.

    With n ≥ 3 the neighbours are base−1, base, base+1; with fewer cells every cell is a
    neighbour once, so no pair is found twice."""
    if n < 3:
        return a
    c = base + a - 1
    if c < 0 or c >= n:
        if not periodic:
            return -1
        c %= n
    return c


@kernel
def grid_shape(lo, hi, cell, n_spheres):
    """Cells per axis (≥ 1) of side ≥ ``cell``, coarsened until at most 8 N + 4096 cells."""
    nc = np.empty(3, np.int64)
    while True:
        for k in range(3):
            nc[k] = max(1, int((hi[k] - lo[k]) / cell))
        if nc[0] * nc[1] * nc[2] <= 8 * n_spheres + 4096:
            return nc
        cell *= 1.26


@kernel
def build_pairs(sx, srad, sbody, sactive, lo, hi, periodic, cutoff_extra, same_body_excluded,
                old_start, old_j, old_hist, new_start, new_j, new_hist):
    """Fill the half pair list (i < j, CSR by i) of active spheres closer than r_i + r_j + skin.

    History (every column) of a pair already in the old list is copied, new pairs start at zero. Returns the
    number of pairs; if it exceeds the capacity of ``new_j`` nothing beyond it is written and
    the caller must grow the arrays and call again (the old list is never touched)."""
    ns = sx.shape[0]
    cap = new_j.shape[0]
    rmax = 0.0
    for i in range(ns):
        if sactive[i] and srad[i] > rmax:
            rmax = srad[i]
    cell = 2.0 * rmax + cutoff_extra
    nc = grid_shape(lo, hi, cell, ns)
    size = np.empty(3)
    for k in range(3):
        size[k] = (hi[k] - lo[k]) / nc[k]
    head = -np.ones(nc[0] * nc[1] * nc[2], np.int64)
    nxt = np.empty(ns, np.int64)
    cidx = np.empty((ns, 3), np.int64)
    for i in range(ns - 1, -1, -1):
        if not sactive[i]:
            continue
        for k in range(3):
            c = int(math.floor((sx[i, k] - lo[k]) / size[k]))
            if periodic[k]:
                c %= nc[k]
            else:
                c = min(max(c, 0), nc[k] - 1)
            cidx[i, k] = c
        flat = (cidx[i, 0] * nc[1] + cidx[i, 1]) * nc[2] + cidx[i, 2]
        nxt[i] = head[flat]
        head[flat] = i
    length = hi - lo
    count = 0
    for i in range(ns):
        new_start[i] = min(count, cap)
        if not sactive[i]:
            continue
        for ax in range(3 if nc[0] >= 3 else nc[0]):
            cx = neighbour_cell(cidx[i, 0], ax, nc[0], periodic[0])
            if cx < 0:
                continue
            for ay in range(3 if nc[1] >= 3 else nc[1]):
                cy = neighbour_cell(cidx[i, 1], ay, nc[1], periodic[1])
                if cy < 0:
                    continue
                for az in range(3 if nc[2] >= 3 else nc[2]):
                    cz = neighbour_cell(cidx[i, 2], az, nc[2], periodic[2])
                    if cz < 0:
                        continue
                    j = head[(cx * nc[1] + cy) * nc[2] + cz]
                    while j >= 0:
                        if j > i and not (same_body_excluded and sbody[i] == sbody[j]):
                            dx = min_image(sx[i, 0] - sx[j, 0], length[0], periodic[0])
                            dy = min_image(sx[i, 1] - sx[j, 1], length[1], periodic[1])
                            dz = min_image(sx[i, 2] - sx[j, 2], length[2], periodic[2])
                            reach = srad[i] + srad[j] + cutoff_extra
                            if dx * dx + dy * dy + dz * dz < reach * reach:
                                if count < cap:
                                    new_j[count] = j
                                    kept = -1
                                    for k in range(old_start[i], old_start[i + 1]):
                                        if old_j[k] == j:
                                            kept = k
                                            break
                                    for c in range(new_hist.shape[1]):
                                        new_hist[count, c] = old_hist[kept, c] if kept >= 0 else 0.0
                                count += 1
                        j = nxt[j]
    new_start[ns] = min(count, cap)
    return count
