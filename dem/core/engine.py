"""The engine: a scene turned into arrays (structure of arrays) and its compiled step."""
from __future__ import annotations

import time

import numba
import numpy as np

from dem.errors import InstabilityError
from dem.core.kernels.mesh import MAX_WIRE_CONTACTS
from dem.core.kernels.compiled import make_advance, on_disk
from dem.core.kernels.records import (ACTIVE, HISTORY, N_COUNTERS, NAN, OK, OVERFLOW, REBUILD, REMOVED, WAITING, Bodies,
                              Materials, Mesh, Pairs, Run, Spheres, Walls)
from dem.model.materials import effective_shear, effective_youngs
from dem.core.scene import Scene
from dem.model.shapes import unit_shape

#: counters of an engine that ``Engine.state`` keeps beside its arrays
STATE_SCALARS = ("steps", "sphere_steps", "compile_seconds", "compile_cpu_seconds")
#: arrays whose capacity grows during a run (pair lists): restored by replacement
GROWING = ("pj", "phist", "nj", "nhist")
#: arrays that states of earlier versions of the engine hold and this one no longer needs
RETIRED = ("scratch",)
#: active spheres from which a multi-threaded engine steps on its threads: below, the cost of
#: starting the threads for each parallel loop outweighs the split (measured by ``make bench``)
THREADED_MIN_SPHERES = 1000


def thread_count(threads) -> int:
    """``threads`` checked: a whole number from 1 to NUMBA_NUM_THREADS, or None for all of them."""
    most = numba.config.NUMBA_NUM_THREADS
    if threads is None:
        return most
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= threads <= most:
        raise ValueError(f"threads = {threads!r}; allowed: a whole number from 1 to {most} "
                         "(NUMBA_NUM_THREADS), or None for all of them")
    return int(threads)


class Engine:
    """Arrays of one scene and the step compiled for its effects.

    Bodies (particles) carry centre of mass, velocity, angular velocity, orientation, mass and
    principal inertia; spheres carry their body, body-frame offset, radius and material."""

    def __init__(self, scene: Scene, effects=None, threads: int | None = 1):
        """``effects``: compile more effects than the scene needs (benchmarks of idle code);
        ``threads``: numba threads of the step (``thread_count``; None: all). With more than
        one, a step with at least THREADED_MIN_SPHERES active spheres runs the threaded step,
        which sums every force per body in the serial order: any thread count gives the
        same results bit for bit."""
        self.scene = scene
        self.effects = scene.effects if effects is None else effects
        missing = [k for k, v in vars(scene.effects).items() if v and not getattr(self.effects, k)]
        if missing:
            raise ValueError(f"Engine effects: the scene needs {missing}, which are switched off")
        try:
            self.threads = thread_count(threads)
        except ValueError as err:
            raise ValueError(f"Engine: {err}") from None
        self._arrays()
        self._serial = make_advance(self.effects, False)
        self._threaded = make_advance(self.effects, True) if self.threads > 1 else None
        self._compiled = set()              # the kernels this engine has called
        self.dt = scene.dt
        self.time = 0.0
        self.steps = 0
        self.sphere_steps = 0
        self.max_overlap_ratio = 0.0
        self.compile_seconds = 0.0          # wall time (s) of the step's compilation
        self.compile_cpu_seconds = 0.0      # its CPU time (s)

    # ------------------------------------------------------------------ set-up
    def _arrays(self):
        sc = self.scene
        names = [m.name for m in sc.materials]
        index = {n: k for k, n in enumerate(names)}
        nm = len(names)
        self.estar = np.zeros((nm, nm))
        self.gstar = np.zeros((nm, nm))
        self.damp = np.zeros((nm, nm))
        self.mu = np.zeros((nm, nm))
        self.mur = np.zeros((nm, nm))
        for a in sc.materials:
            for b in sc.materials:
                i, j = index[a.name], index[b.name]
                self.estar[i, j] = effective_youngs(a, b)
                self.gstar[i, j] = effective_shear(a, b)
                key = tuple(sorted((a.name, b.name)))
                if key in sc.interactions:
                    it = sc.interactions[key]
                    self.damp[i, j] = it.damping_factor
                    self.mu[i, j] = it.friction
                    self.mur[i, j] = it.rolling_friction
        diam = sc.all_particles("diameter")
        shapes = sc.all_particles("shape")
        mats = [index[m] for m in sc.particle_material()]
        nb = diam.size
        self.bmass = np.empty(nb)
        self.binertia = np.empty((nb, 3))
        sbody, soff, srad, smat = [], [], [], []
        for b, (d, shape, m) in enumerate(zip(diam, shapes, mats)):
            u = unit_shape(shape)
            r = d / u.virtual_diameter             # sphere radius: the clump has d_v = d
            rho = sc.materials[m].density
            self.bmass[b] = rho * u.volume * r**3
            self.binertia[b] = rho * u.inertia * r**5
            for off in u.offsets:
                sbody.append(b)
                soff.append(off * r)
                srad.append(r)
                smat.append(m)
        self.sbody = np.array(sbody, np.int64)
        # spheres of body b are sbody[bsph[b]:bsph[b + 1]] (appended body by body)
        self.bsph = np.searchsorted(self.sbody, np.arange(nb + 1)).astype(np.int64)
        self.soff = np.array(soff, float).reshape(-1, 3)
        self.srad = np.array(srad, float)
        self.smat = np.array(smat, np.int64)
        ns = self.sbody.size
        self.bx = sc.all_particles("position").copy()
        self.bv = sc.all_particles("velocity").copy()
        self.bw = sc.all_particles("angular_velocity").copy()
        self.bq = sc.all_particles("orientation").copy()
        self.brelease = sc.all_particles("release_time").copy()
        self.bstate = np.where(self.brelease > 0, WAITING, ACTIVE).astype(np.int8)
        self.bexit_t = np.full(nb, np.nan)
        self.bforce = np.zeros((nb, 3))
        self.btorque = np.zeros((nb, 3))
        self.broll = np.zeros(nb)
        self.bprev = np.zeros((nb, 3))
        self.sx = self.bx if not self.effects.clumps else np.empty((ns, 3))
        self.sactive = self.bstate[self.sbody] == ACTIVE
        self._sphere_positions()
        self.sx0 = self.sx.copy()
        cap = 12 * ns + 64 if self.effects.pairs else 1
        self.pstart = np.zeros(ns + 1, np.int64)
        self.pj = np.zeros(cap, np.int64)
        self.phist = np.zeros((cap, HISTORY))
        self.nstart = np.zeros(ns + 1, np.int64)
        self.nj = np.zeros(cap, np.int64)
        self.nhist = np.zeros((cap, HISTORY))
        walls = sc.walls
        nw = len(walls)
        self.wp0 = np.array([w.point for w in walls], float).reshape(nw, 3)
        self.wn = np.array([w.normal for w in walls], float).reshape(nw, 3)
        self.wmat = np.array([index[w.material] for w in walls], np.int64)
        self.wamp = np.array([np.multiply(w.motion.amplitude, w.motion.direction) if w.motion else (0, 0, 0)
                              for w in walls], float).reshape(nw, 3)
        self.womega = np.array([w.motion.omega if w.motion else 0.0 for w in walls], float)
        self.whist = np.zeros((ns if nw else 0, nw, HISTORY))
        box = sc.domain
        self.lo = np.array(box.lower if box else (0.0, 0.0, 0.0), float)
        self.hi = np.array(box.upper if box else (1.0, 1.0, 1.0), float)
        self.periodic = np.array(box.periodic if box else (False, False, False), np.bool_)
        waiting = np.flatnonzero(self.bstate == WAITING)
        self.feed_order = waiting[np.argsort(self.brelease[waiting], kind="stable")].astype(np.int64)
        self.counters = np.zeros(N_COUNTERS, np.int64)
        self.counters[REBUILD] = 1                 # build the pair list on the first step
        self.gravity = np.array(sc.gravity, float)
        self._mesh_arrays(index, nb, ns)
        self.skin = sc.skin if sc.skin is not None else 0.5 * float(diam.max()) * 0.5

    def _mesh_arrays(self, index, nb, ns):
        """Panels, wire pattern, screen motion, product records (empty without a screen)."""
        scr = self.scene.screen
        self.bfate = np.zeros(nb, np.int8)
        self.bpanel = np.full(nb, -1, np.int8)
        self.bexit_x = np.full((nb, 3), np.nan)
        self.bland = np.full(nb, np.nan)        # first contact with the deck (s)
        reach = np.linalg.norm(self.soff, axis=1) + self.srad
        self.bbound = np.zeros(nb)
        np.maximum.at(self.bbound, self.sbody, reach)
        if scr is None:
            self.mesh_org = self.mesh_tan = self.mesh_nrm = np.zeros((0, 3))
            self.mesh_len = np.zeros(0)
            self.mesh_par = np.zeros(7)
            self.mesh_motion = np.zeros(4)
            self.mesh_mat = 0
            self.mids = np.zeros((0, MAX_WIRE_CONTACTS), np.int64)
            self.mhist = np.zeros((0, MAX_WIRE_CONTACTS, HISTORY))
            return
        self.mesh_org, self.mesh_tan, self.mesh_nrm, self.mesh_len = scr.panels()
        box = self.scene.domain
        periodic_y = box is not None and box.periodic[1]
        p = scr.pitch
        self.mesh_par = np.array([p, 0.5 * scr.wire_diameter, scr.width, float(periodic_y),
                                  0.5 * p, 0.5 * p, scr.discharge_x])
        m = scr.motion
        self.mesh_motion = np.array([*(np.multiply(m.amplitude, m.direction)), m.omega] if m else [0.0] * 4)
        self.mesh_mat = index[scr.material]
        self.mids = np.full((ns, MAX_WIRE_CONTACTS), -1, np.int64)
        self.mhist = np.zeros((ns, MAX_WIRE_CONTACTS, HISTORY))

    def _sphere_positions(self):
        if self.effects.clumps:
            self.sx[:] = self.bx[self.sbody] + rotate_vectors(self.bq[self.sbody], self.soff)

    # ------------------------------------------------------------------ stepping
    def advance(self, nsteps: int):
        """Advance ``nsteps`` steps; raise InstabilityError naming particle, step and cause."""
        if nsteps <= 0:
            return
        t0, c0 = time.perf_counter(), time.process_time()
        spheres_in = int(self.sactive.sum())
        step = self._kernel(spheres_in)
        first = step not in self._compiled
        resume = False
        done_total = 0
        # only the threaded step sets numba's thread count: each of numba's thread calls takes
        # its threading layer's lock, shared by every process forked from one parent, and a
        # process killed while holding it (a dask worker its nanny restarts) would leave the
        # next one waiting for it forever
        threaded = step is self._threaded
        threads = self.threads if threaded else 1
        while True:
            outer = numba.get_num_threads() if threaded else 0
            if threaded:
                numba.set_num_threads(threads)
            try:
                status, index, done, ratio = step(
                    nsteps - done_total, self.time + done_total * self.dt, self.dt, resume, self.skin,
                    self.scene.overlap_limit, threads, *self.records())
            finally:
                if threaded:
                    numba.set_num_threads(outer)
            self.max_overlap_ratio = max(self.max_overlap_ratio, ratio)
            if first:
                first = False
                self._compiled.add(step)
                self.compile_seconds += time.perf_counter() - t0
                self.compile_cpu_seconds += time.process_time() - c0
            done_total += done
            if status == OVERFLOW:
                self._grow(int(index))
                resume = True
                continue
            break
        self.steps += done_total
        self.sphere_steps += spheres_in * done_total
        self.time = self.steps * self.dt
        if status == OK:
            return
        step = self.steps + 1
        if status == NAN:
            cause = "its velocity or angular velocity became NaN or infinite"
            who = f"particle {index}"
        else:
            cause = (f"an overlap exceeded the bound of {self.scene.overlap_limit:g} of the smaller "
                     "radius (time step too large, impact too fast or material too soft)")
            who = f"particle {int(self.sbody[index])} (sphere {index})"
        raise InstabilityError(f"unstable run: {who} at step {step} (t = {step * self.dt:.6e} s): {cause}")

    def records(self) -> tuple:
        """The step's arguments after the scalars: the engine's arrays as the named records of
        ``dem.core.kernels.records`` (views, not copies: the step writes into the engine)."""
        return (
            Bodies(self.bx, self.bv, self.bw, self.bq, self.bmass, self.binertia, self.bstate,
                   self.brelease, self.bexit_t, self.bforce, self.btorque, self.broll, self.bfate,
                   self.bpanel, self.bexit_x, self.bbound, self.bland, self.bprev),
            Spheres(self.sbody, self.bsph, self.soff, self.srad, self.smat, self.sx, self.sx0, self.sactive),
            Pairs(self.pstart, self.pj, self.phist, self.nstart, self.nj, self.nhist),
            Walls(self.wp0, self.wn, self.wmat, self.wamp, self.womega, self.whist),
            Mesh(self.mesh_org, self.mesh_tan, self.mesh_nrm, self.mesh_len, self.mesh_par,
                 self.mesh_motion, self.mesh_mat, self.mids, self.mhist),
            Materials(self.estar, self.gstar, self.damp, self.mu, self.mur),
            Run(self.lo, self.hi, self.periodic, self.gravity, self.feed_order, self.counters))

    def _grow(self, needed: int):
        cap = int(needed * 1.5) + 64
        old_j, old_hist = self.pj, self.phist
        self.pj = np.zeros(cap, np.int64)
        self.pj[: old_j.size] = old_j
        self.nj = np.zeros(cap, np.int64)
        self.phist = np.zeros((cap, HISTORY))
        self.phist[: old_hist.shape[0]] = old_hist
        self.nhist = np.zeros((cap, HISTORY))

    # ------------------------------------------------------------------ state
    def state(self) -> dict:
        """A copy of the engine's whole state as named numpy arrays: every array it holds
        (positions, velocities, orientations, the last forces, states, pair lists at their
        grown capacity, contact histories, feed and rebuild counters, product records, and the
        constants of the scene) and the step counters. An engine of the same scene that
        ``restore``s it continues bit for bit, given the same ``advance`` calls."""
        out = {k: getattr(self, k).copy() for k in self._array_names()}
        out.update({k: np.asarray(getattr(self, k)) for k in STATE_SCALARS})
        return out

    def restore(self, state: dict):
        """Put back a ``state()`` of an engine of the same scene (ValueError if it does not fit)."""
        names = self._array_names()
        odd = (set(state) - set(RETIRED)) ^ (names | set(STATE_SCALARS))
        if odd:
            raise ValueError(f"Engine.restore: the state's arrays {sorted(odd)} do not "
                             "fit this engine (a state of another scene or model version?)")
        for name in names:
            self._put(name, np.asarray(state[name]))
        for name in STATE_SCALARS:
            setattr(self, name, np.asarray(state[name]).item())
        self.time = self.steps * self.dt

    def _array_names(self) -> set:
        return {k for k, v in vars(self).items() if isinstance(v, np.ndarray)}

    def _put(self, name: str, saved: np.ndarray):
        """Copy ``saved`` into array ``name`` in place (arrays that alias stay aliases); a
        growing pair list takes the saved capacity."""
        current = getattr(self, name)
        if name in GROWING:
            setattr(self, name, saved.astype(current.dtype, copy=True))
        elif saved.shape != current.shape or saved.dtype != current.dtype:
            raise ValueError(f"Engine.restore: {name} is {saved.dtype}{saved.shape} in the state, "
                             f"{current.dtype}{current.shape} in this engine (another scene?)")
        else:
            current[...] = saved

    def _kernel(self, spheres: int):
        """The compiled step for a call that starts with ``spheres`` active spheres."""
        if self._threaded is not None and spheres >= THREADED_MIN_SPHERES:
            return self._threaded
        return self._serial

    @property
    def compile_state(self) -> str:
        """Of the step the next ``advance`` calls: "compiled" (this process holds it),
        "cached" (its machine code is on disk: loaded in about a second) or "compile" (it
        must be compiled first)."""
        step = self._kernel(int(self.sactive.sum()))
        if step.signatures:
            return "compiled"
        return "cached" if on_disk(self.effects, step is self._threaded) else "compile"

    @property
    def active(self) -> np.ndarray:
        """(N,) bool: particles currently in the run."""
        return self.bstate == ACTIVE

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy (J) of the active particles."""
        a = self.active
        trans = 0.5 * np.sum(self.bmass[a] * np.sum(self.bv[a] ** 2, axis=1))
        if self.effects.clumps:
            wb = rotate_vectors(self.bq[a], self.bw[a], inverse=True)
            rot = 0.5 * np.sum(self.binertia[a] * wb**2)
        else:
            rot = 0.5 * np.sum(self.binertia[a, 0] * np.sum(self.bw[a] ** 2, axis=1))
        return float(trans + rot)


def rotate_vectors(q: np.ndarray, v: np.ndarray, inverse: bool = False) -> np.ndarray:
    """Rotate vectors v (n, 3) by unit quaternions q (n, 4) (w, x, y, z); ``inverse``: by q*."""
    w, u = q[:, :1], (-q[:, 1:] if inverse else q[:, 1:])
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)
