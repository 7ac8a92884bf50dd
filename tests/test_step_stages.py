"""The stages of the step on their own (dem.core.kernels.step, every effect on), on the arrays of the
golden screen scene: the active lists, the feed's blocked releases, removal through a closed
side, and the non-finite check of the final kick."""
import math

import numpy as np

from dem.core.engine import Engine
from dem.core.kernels import step
from dem.core.kernels.records import ACTIVE, FEED_BLOCKED, FEED_NEXT, FEED_RETRY, LOST, NAN, OK, REBUILD, REMOVED

from _golden import screen_scene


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
    assert step.move(0.25, 1e-6, 0.0, 0.0, -9.81, 0.0, 0.0, 0.0, bodies, mesh, run, abody, abody.size)
    assert e.bstate[b] == REMOVED and e.bfate[b] == LOST and e.bexit_t[b] == 0.25
    np.testing.assert_array_equal(e.bexit_x[b], e.bx[b])


def test_the_final_kick_names_the_first_body_whose_velocity_is_not_finite():
    e, (bodies, spheres, *_) = _engine()
    e.bstate[[3, 4]] = ACTIVE
    e.bforce[4, 2] = math.inf
    abody, _ = _lists(bodies, spheres)
    assert step.final_kick(1e-6, 0.0, 0.0, -9.81, bodies, abody, abody.size, np.empty(e.bstate.size, np.bool_)) == (NAN, 4)
    e.bforce[4, 2] = 0.0
    e.bv[4] = 0.0
    assert step.final_kick(1e-6, 0.0, 0.0, -9.81, bodies, abody, abody.size, np.empty(e.bstate.size, np.bool_)) == (OK, -1)
