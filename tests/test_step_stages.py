"""The stages of the step on their own (dem.core.kernels.step, every effect on), on the arrays of the
golden scenes: the active lists, the feed's blocked releases, removal through a closed side, the
forces zeroed and the skin checked by the moves, the non-finite check after the second half kick,
the midpoint rotation, and the pair list's chunks (one per thread), which must
leave every force the same bits as one chunk."""
import math
import sys

import numpy as np
import pytest

import dem
import dem.core.engine
from dem.core.engine import Engine
from dem.core.kernels import rigid, step
from dem.core.kernels.compiled import make_advance
from dem.faces.bench.beds import bed_scene, settled_bed
from dem.core.kernels.records import (ACTIVE, FEED_BLOCKED, FEED_NEXT, FEED_RETRY, LOST, NAN, NORMAL_FORCE, OK, REBUILD,
                                      REMOVED)

from _dem_theory import SAND, interactions
from _golden import box_scene, screen_scene


def _engine():
    e = Engine(screen_scene())
    return e, e.records()


def _lists(bodies, spheres):
    abody = np.empty(bodies.state.shape[0], np.int64)
    asph = np.empty(spheres.active.shape[0], np.int64)
    na, nsa = step.active_lists(bodies, spheres, abody, asph)
    return abody[:na], asph[:nsa]


def test_active_lists_are_the_active_bodies_and_spheres_ascending():
    e, (bodies, spheres, *_) = _engine()
    e.bstate[[2, 5, 7]] = ACTIVE
    e.sactive[:] = e.bstate[e.sbody] == ACTIVE
    abody, asph = _lists(bodies, spheres)
    assert abody.tolist() == [2, 5, 7]
    assert asph.tolist() == np.flatnonzero(np.isin(e.sbody, [2, 5, 7])).tolist()


def test_a_release_onto_an_active_sphere_is_blocked_and_retried_every_few_steps():
    e, (bodies, spheres, pairs, walls, mesh, materials, run) = _engine()
    first, second = e.feed_order[:2]
    t = e.brelease[second] + 1e-6                       # both are due
    assert step.release(0, t, bodies, spheres, run)     # the first goes, the second too (no overlap)
    assert e.counters[FEED_NEXT] == 2 and e.counters[REBUILD] == 1
    assert e.bstate[first] == ACTIVE == e.bstate[second]
    # park the first body's spheres on the third's: its release is blocked
    third = e.feed_order[2]
    s3 = e.bsph[third]
    e.sx[e.bsph[first]:e.bsph[first + 1]] = e.bx[third] + e.soff[s3]
    t = e.brelease[third] + 1e-6
    assert not step.release(0, t, bodies, spheres, run)
    assert e.counters[FEED_BLOCKED] == 1 and e.bstate[third] != ACTIVE
    e.sx[e.bsph[first]:e.bsph[first + 1]] += 1.0        # moved away, but not a retry step yet
    assert not step.release(1, t, bodies, spheres, run) and e.counters[FEED_NEXT] == 2
    assert step.release(FEED_RETRY, t, bodies, spheres, run)
    assert e.bstate[third] == ACTIVE and e.counters[FEED_BLOCKED] == 0 and e.counters[FEED_NEXT] == 3


def test_a_body_beyond_a_closed_side_is_lost_there():
    e, (bodies, spheres, pairs, walls, mesh, materials, run) = _engine()
    b = e.feed_order[0]
    e.bstate[b] = ACTIVE
    e.bx[b] = [e.lo[0] - 1e-3, 0.5 * (e.lo[1] + e.hi[1]), 0.5 * (e.lo[2] + e.hi[2])]   # behind x = lo
    e.bv[b] = 0.0
    abody, _ = _lists(bodies, spheres)
    nb = e.bstate.size
    assert step.move(0.25, 1e-6, 0.0, 0.0, -9.81, 0.0, 0.0, 0.0, 3e-4, bodies, spheres, mesh, run, abody,
                     abody.size, 1, np.empty((1, step.ROT_ROWS, nb)), np.empty((1, nb), np.int64), False,
                     np.empty(nb, np.bool_)) == (True, False, False)
    assert e.bstate[b] == REMOVED and e.bfate[b] == LOST and e.bexit_t[b] == 0.25
    assert not e.sactive[e.bsph[b]:e.bsph[b + 1]].any(), "its spheres left with it"
    np.testing.assert_array_equal(e.bexit_x[b], e.bx[b])


def test_move_zeroes_the_forces_keeps_the_last_and_says_when_a_sphere_left_the_skin():
    """``move`` keeps each active body's contact force as ``prev_force`` and zeroes its force,
    torque and rolling capacity, and reports a sphere moved more than half the skin since the
    last rebuild (and none when all stay within it)."""
    e, (bodies, spheres, pairs, walls, mesh, materials, run) = _engine()
    b = e.feed_order[0]
    e.bstate[b] = ACTIVE
    e.sactive[:] = e.bstate[e.sbody] == ACTIVE
    e.bv[b] = 0.0
    e.bw[b] = 0.0
    e.bforce[b], e.btorque[b], e.broll[b] = [1e-9, 2e-9, 3e-9], [4e-12, 5e-12, 6e-12], 7e-12
    abody, _ = _lists(bodies, spheres)
    nb = e.bstate.size
    args = (np.empty((1, step.ROT_ROWS, nb)), np.empty((1, nb), np.int64), False, np.empty(nb, np.bool_))
    e.sx0[:] = e.sx
    assert step.move(1e-6, 1e-6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3e-4, bodies, spheres, mesh, run, abody, abody.size,
                     1, *args) == (False, False, False)
    np.testing.assert_array_equal(e.bprev[b], [1e-9, 2e-9, 3e-9])
    assert not e.bforce[b].any() and not e.btorque[b].any() and e.broll[b] == 0.0
    s = e.bsph[b]
    e.sx0[s] -= [2e-4, 0.0, 0.0]                      # 0.2 mm from the last rebuild: beyond half of 0.3 mm
    assert step.move(2e-6, 1e-6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3e-4, bodies, spheres, mesh, run, abody, abody.size,
                     1, *args) == (False, True, False)


@pytest.mark.parametrize("dense", [True, False])
def test_the_body_stage_names_the_first_body_whose_velocity_is_not_finite(dense):
    """``body_forces`` ends with each body's second half kick; a body whose velocity is no
    longer finite is flagged, and ``first_not_finite`` names the first in the active list. The
    active bodies lie close (one run of the kicks' loop, inactive ones within it) or far apart
    (a run each): each gets v_z = g dt/2 where finite, and an inactive body's velocity stays as
    it was."""
    e, (bodies, spheres, pairs, walls, mesh, materials, run) = _engine()
    nb, cap = e.bstate.size, e.pj.size
    active = [3, 4, 6] if dense else [0, 4, nb - 1]
    e.bstate[active] = ACTIVE
    e.sactive[:] = e.bstate[e.sbody] == ACTIVE
    abody, _ = _lists(bodies, spheres)
    assert (np.diff(abody).max() <= step.RUN_GAP) == dense
    finite = np.empty(nb, np.bool_)
    for bad_bodies in (active[1:], []):
        e.bforce[:] = 0.0
        e.bv[:] = 0.0
        e.bv[e.bstate != ACTIVE] = 7.0
        e.bforce[bad_bodies, 2] = math.inf
        place = np.empty((walls.point.shape[0], 9))
        step.wall_places(walls, 0.0, place)
        out = step.body_forces(1e-6, 1e-6, 0.0, 0.0, -9.81, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, bodies, spheres, walls,
                               mesh, materials, abody, abody.size, 1, np.zeros(nb + 1, np.int64),
                               np.zeros(2 * cap, np.bool_), np.empty((2 * cap, 7)), place,
                               np.ones((nb, walls.point.shape[0]), np.bool_), np.empty((1, 8), np.int64),
                               np.empty((1, 8, 5)), np.empty((1, 3)), finite, *_plane_scratch(), True)
        assert out[2] == bool(bad_bodies)
        assert step.first_not_finite(abody, abody.size, finite) == (bad_bodies[0] if bad_bodies else -1)
        good = [b for b in active if b not in bad_bodies]
        assert (e.bv[good, 2] == 0.5e-6 * -9.81).all() and (e.bv[e.bstate != ACTIVE] == 7.0).all()


def _plane_scratch():
    """The scratch of one chunk's batches of plane contacts (``law_scratch``)."""
    law_in, law_out, _, wl = step.law_scratch(1, 0)
    return law_in, law_out, wl


def _split(sbody, pstart, pj, nchunks):
    nb, cap = int(sbody.max()) + 1, pj.size
    cfirst, low, pside, pentry = (np.empty(nchunks + 1, np.int64), np.empty(nb, np.int64),
                                  np.empty(cap, np.uint8), np.empty((cap, 2), np.int64))
    bstart = np.empty(nb + 1, np.int64)
    step.split_pairs(sbody, pstart, pj, nb, nchunks, cfirst, low, pside, pentry, bstart)
    entries = np.full(bstart[-1], -1)            # each slot's side, 2p + k, from pentry
    for p in range(pstart[-1]):
        for k in range(2):
            if pentry[p, k] >= 0:
                assert entries[pentry[p, k]] == -1, "two sides in one slot"
                entries[pentry[p, k]] = 2 * p + k
    assert (entries >= 0).all(), "a slot no side fills"
    return cfirst, pside, pentry, bstart, entries


def test_split_pairs_sums_each_side_of_each_pair_once_and_in_pair_order():
    """A random half list over clumps of 1 to 3 spheres in 1 to 5 chunks: each side of a pair is
    summed once, in place by its chunk or from the body's entries; a body's in-place sides all
    come before its entries, and its entries are in ascending pair order."""
    rng = np.random.default_rng(11)
    sbody = np.repeat(np.arange(60), rng.integers(1, 4, 60))
    ns = sbody.size
    rows = [sorted(rng.choice(np.arange(i + 1, ns), min(ns - i - 1, rng.integers(0, 7)), replace=False))
            if i < ns - 1 else [] for i in range(ns)]
    pstart = np.concatenate([[0], np.cumsum([len(r) for r in rows])]).astype(np.int64)
    pj = np.array([j for r in rows for j in r], np.int64)
    for nchunks in (1, 2, 3, 5):
        cfirst, pside, pentry, bstart, entries = _split(sbody, pstart, pj, nchunks)
        assert cfirst[0] == 0 and cfirst[-1] == ns and np.all(np.diff(cfirst) >= 0)
        sides = {b: [] for b in range(sbody.max() + 1)}       # per body: (pair, in place?) in pair order
        for c in range(nchunks):
            for i in range(cfirst[c], cfirst[c + 1]):
                for p in range(pstart[i], pstart[i + 1]):
                    for k in range(2):           # a side's slot is its entry, or none (in place)
                        slot = pentry[p, k]
                        assert (slot >= 0) == bool(pside[p] & (1 << k))
                    sides[sbody[i]].append((2 * p, pside[p] & 1 == 0))
                    sides[sbody[pj[p]]].append((2 * p + 1, pside[p] & 2 == 0))
        for b, seq in sides.items():
            in_place = [flag for _, flag in seq]
            assert in_place == sorted(in_place, reverse=True), f"{nchunks} chunks, body {b}"
            assert entries[bstart[b]:bstart[b + 1]].tolist() == [e for e, flag in seq if not flag]
        listed = pside[:pstart[-1]]
        assert (listed & step.TOUCHED).all(), "a rebuild lets the first walk reset every pair apart"
        if nchunks == 1:
            assert not (listed & step.SIDES).any()


def test_the_forces_are_the_same_bits_in_any_number_of_chunks():
    """The bench's settled bed of 2 000 spheres on its vibrating floor: pair forces in 2, 3 and 5
    chunks, then the per-body stage (the sides in slots, then the floor, then the kick), equal
    one chunk's bit for bit; the threaded copy of the step for the scene's effects, its loops called here on
    one thread. The floor's contacts fill several batches of its law, which begin at other
    spheres in each number of chunks."""
    e = Engine(bed_scene(*settled_bed(2000), vibrating=True))
    e.advance(200)                         # the floor, rising, has not yet thrown the bed off
    assert (e.whist[:, 0, NORMAL_FORCE] != 0.0).sum() > 3 * step.BATCH
    stages = sys.modules[make_advance(e.effects, True).py_func.__module__]
    state = e.state()
    results = {}
    for nchunks in (1, 2, 3, 5):
        e.restore(state)
        bodies, spheres, pairs, walls, mesh, materials, run = e.records()
        abody, asph = _lists(bodies, spheres)
        t1 = e.time + e.dt
        place = np.empty((walls.point.shape[0], 9))
        stages.wall_places(walls, t1, place)
        cfirst, pside, pentry, bstart, _ = _split(e.sbody, pairs.start, pairs.j, nchunks)
        etouch, eslot = np.zeros(2 * pairs.j.size, np.bool_), np.empty((2 * pairs.j.size, 7))
        cmax, cover = np.empty(nchunks), np.empty(nchunks, np.int64)
        scratch = stages.law_scratch(nchunks, pairs.j.size)
        e.bforce[:], e.btorque[:], e.broll[:] = 0.0, 0.0, 0.0
        stages.pair_forces(e.dt, 0.5, bodies, spheres, pairs, materials, run, asph, asph.size, nchunks, cfirst,
                           pside, pentry, etouch, eslot, cmax, cover, *scratch[:3])
        assert (cover == -1).all()
        stages.body_forces(t1, e.dt, *run.gravity, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, bodies, spheres, walls, mesh, materials,
                           abody, abody.size, nchunks, bstart, etouch, eslot, place,
                           np.ones((e.bstate.size, walls.point.shape[0]), np.bool_),
                           np.empty((nchunks, 8), np.int64), np.empty((nchunks, 8, 5)), np.empty((nchunks, 3)),
                           np.empty(e.bstate.size, np.bool_), scratch[0], scratch[1], scratch[3], True)
        results[nchunks] = (np.concatenate([e.bforce.ravel(), e.btorque.ravel(), e.broll, e.phist.ravel(),
                                            e.whist.ravel(), e.bv.ravel(), e.bw.ravel()]), etouch[:bstart[-1]].sum())
    one, _ = results[1]
    assert (e.bforce != 0).any(axis=1).sum() > 500 and (e.whist != 0).any()
    for nchunks in (2, 3, 5):
        forces, slotted = results[nchunks]
        assert slotted > 0, f"{nchunks} chunks: no pair side in a slot"
        assert np.array_equal(forces, one), f"{nchunks} chunks"


def test_the_turn_series_is_sine_and_cosine_to_the_unit_roundoff():
    """rigid.turn_series (a = |ω| h/2 up to SERIES_ANGLE) against libm's sin(a)/|ω| and cos(a):
    within 2 units in the last place, |ω| = 0 included (s = h/2, c = 1 exactly)."""
    h = 1e-6
    for a in np.concatenate([[0.0], np.geomspace(1e-9, rigid.SERIES_ANGLE, 400)]):
        wn = 2.0 * a / h
        s, c = rigid.turn_series(wn * wn, h)
        s_ref = 0.5 * h if a == 0 else math.sin(a) / wn
        assert abs(s - s_ref) <= 2 * np.spacing(s_ref), a
        assert abs(c - math.cos(a)) <= 2 * np.spacing(1.0), a
    assert rigid.turn_series(0.0, h) == (0.5 * h, 1.0)


@pytest.mark.parametrize("dt", [1e-3, 1e-5])
def test_rotate_turns_a_body_spinning_about_a_principal_axis_by_its_angle_and_skips_a_removed_one(dt):
    """About a principal axis the midpoint rotation is exact: q' = (cos(|ω|dt/2), sin(|ω|dt/2) ω̂)
    ⊗ q with ω unchanged (to rounding); a body of the list that has left keeps q and ω. At
    dt = 1e-3 s the turns (|ω| dt/2 up to 0.25) are beyond the series, at 1e-5 s within it."""
    rng = np.random.default_rng(5)
    nb = 7
    q = rng.normal(size=(nb, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    inertia = rng.uniform(1.0, 3.0, (nb, 3))
    w_body = np.zeros((nb, 3))
    w_body[np.arange(nb), np.arange(nb) % 3] = rng.uniform(50.0, 500.0, nb)   # along one principal axis
    w = np.array([step.turn(*q[b], *w_body[b]) for b in range(nb)])        # in the world frame
    state = np.full(nb, ACTIVE)
    state[3] = REMOVED
    q0, w0 = q.copy(), w.copy()
    step.rotate(0, nb, dt, np.arange(nb), state, q, inertia, w, np.empty((step.ROT_ROWS, nb)),
                np.empty(nb, np.int64))
    for b in range(nb):
        if b == 3:
            assert np.array_equal(q[b], q0[b]) and np.array_equal(w[b], w0[b])
            continue
        wn = np.linalg.norm(w0[b])
        c, s = math.cos(0.5 * wn * dt), math.sin(0.5 * wn * dt) / wn
        rw, (rx, ry, rz) = c, s * w0[b]
        qw, qx, qy, qz = q0[b]
        expected = [rw * qw - rx * qx - ry * qy - rz * qz, rw * qx + rx * qw + ry * qz - rz * qy,
                    rw * qy - rx * qz + ry * qw + rz * qx, rw * qz + rx * qy - ry * qx + rz * qw]
        np.testing.assert_allclose(q[b], expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(w[b], w0[b], rtol=1e-12)


def test_a_clump_off_a_plane_skips_its_spheres_there_and_changes_no_bit():
    """The golden box (24 clumps of every shape dropped on a vibrating floor plane), once some
    of them touch the floor: the per-body stage with the plane visited for every sphere (wlast
    all true) and with the clumps off it skipped (``planes_touched``) give the same forces,
    torques, histories and velocities bit for bit, and at least half of the clumps skip it."""
    e = Engine(box_scene())
    while not (e.whist != 0).any() and e.steps < 100_000:
        e.advance(1000)
    stages = sys.modules[make_advance(e.effects, False).py_func.__module__]      # the scene's effects only
    state = e.state()
    results, skipped = [], 0
    for visit_all in (True, False):
        e.restore(state)
        bodies, spheres, pairs, walls, mesh, materials, run = e.records()
        abody, _ = _lists(bodies, spheres)
        nb, nw, cap = e.bstate.size, walls.point.shape[0], e.pj.size
        place = np.empty((nw, 9))
        step.wall_places(walls, e.time, place)            # the floor where the last step left it
        wlast = np.ones((nb, nw), np.bool_)
        if not visit_all:
            step.planes_touched(spheres.first, e.whist, wlast)
            far = np.abs(np.einsum("bk,wk->bw", e.bx, e.wn) - np.einsum("wk,wk->w", place[:, :3], e.wn))
            skipped = int((~wlast & (far > e.bbound[:, None] * step.CLEAR))[abody].sum())
        e.bforce[:], e.btorque[:], e.broll[:] = 0.0, 0.0, 0.0
        stages.body_forces(e.time, e.dt, *run.gravity, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, bodies, spheres, walls,
                           mesh, materials, abody, abody.size, 1, np.zeros(nb + 1, np.int64),
                           np.zeros(2 * cap, np.bool_), np.empty((2 * cap, 7)), place, wlast,
                           np.empty((1, 8), np.int64), np.empty((1, 8, 5)), np.empty((1, 3)), np.empty(nb, np.bool_),
                           *_plane_scratch(), True)
        results.append(np.concatenate([e.bforce.ravel(), e.btorque.ravel(), e.broll, e.whist.ravel(),
                                       e.bv.ravel(), e.bw.ravel()]))
    assert (e.whist != 0).any() and skipped > abody.size * nw // 2
    assert np.array_equal(results[0].view(np.int64), results[1].view(np.int64))


@pytest.mark.parametrize("threads", [1, 2])
def test_a_pair_come_apart_in_its_list_keeps_a_history_of_zeros(threads, monkeypatch):
    """Two sand spheres (μ = 0.5) meet obliquely and part, their pair still listed (a wide
    skin): once apart its history (spring and normal force) is +0.0, the same bits as a pair
    that never touched, from which its next contact starts; in the serial and the threaded step."""
    monkeypatch.setattr(dem.core.engine, "THREADED_MIN_SPHERES", 1)   # the threaded step for two spheres
    d = 1e-3
    e = Engine(dem.Scene(materials=[SAND], interactions=interactions(["sand"], 0.5, 0.5),
                         particles=dem.Particles("sand", [d, d], [[0, 0, 0], [1.02 * d, 0.3 * d, 0]],
                                                 [[0.05, 0.0, 0.01], [0, 0, 0]]),
                         gravity=(0, 0, 0), duration=1.0, skin=2 * d), threads=threads)
    e.advance(1)
    pair = e.pstart[0]                            # the one listed pair
    assert e.pstart[-1] == 1
    touched = False
    while True:
        e.advance(20)
        now = e.phist[pair, 3] != 0.0
        if touched and not now:
            break
        touched |= now
        assert e.time < 2e-3, "the spheres never met and parted"
    assert np.linalg.norm(e.bx[1] - e.bx[0]) < d + e.skin and e.pstart[-1] == 1   # still listed
    assert (e.phist[pair].view(np.int64) == 0).all(), e.phist[pair]      # +0.0 bits


@pytest.mark.parametrize("threads", [1, 2])
def test_a_run_in_calls_of_any_length_is_the_same_bits_as_in_one(threads):
    """The bench's bed of 2 000 spheres on its vibrating floor, 60 steps in one call and in calls
    of 1, 2, 3, 10 and 44 steps: a call's last step gives its second half kick in the body
    stage, the others in the next step's ``move``, by the same forces, so every number of the
    state but the compile's timings ends the same bits."""
    scene = bed_scene(*settled_bed(2000), vibrating=True)
    ends = []
    for calls in ([60], [1, 2, 3, 10, 44]):
        e = Engine(scene, threads=threads)
        for n in calls:
            e.advance(n)
        ends.append(e.state())
    assert ends[0].keys() == ends[1].keys()
    for name in sorted(set(ends[0]) - {"compile_seconds", "compile_cpu_seconds"}):
        np.testing.assert_array_equal(ends[0][name], ends[1][name], err_msg=name)
