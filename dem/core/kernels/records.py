"""The arrays of the step as a few named records (numba-compatible named tuples) and the names
of their codes and slots. ``dem.core.engine.Engine`` builds the records for each call of ``advance``."""
from collections import namedtuple

#: body states
WAITING, ACTIVE, REMOVED = 0, 1, 2
#: body fates (dem.screening's fate codes)
ON_SCREEN, UNDERSIZE, OVERSIZE, LOST = 0, 1, 2, 3
#: slots of ``Run.counters``: pairs in the list, next body to feed, list to rebuild (0/1),
#: rebuilds so far, feed blocked (0/1: retry every FEED_RETRY steps)
PAIR_COUNT, FEED_NEXT, REBUILD, REBUILDS, FEED_BLOCKED = range(5)
N_COUNTERS = 5
FEED_RETRY = 16
#: slots of ``Mesh.motion``: A ê (m) and ω (rad/s) of the screen
MOTION_X, MOTION_Y, MOTION_Z, MOTION_OMEGA = range(4)
#: a contact's history (pairs, planes, wires): the tangential spring (m, three values, kept
#: with friction) and the contact's normal force of the last step (N)
SPRING, NORMAL_FORCE, HISTORY = 0, 3, 4
#: status of ``advance``
OK, NAN, OVERLAP, OVERFLOW = 0, 1, 2, 3

#: per body: centre x (m), velocity v (m/s), angular velocity w (rad/s, world), orientation q
#: (w, x, y, z), mass (kg), principal inertia (kg m²), state, release time (s), exit time (s),
#: force (N), torque (N m), roll (rolling-torque capacity, N m), fate, panel passed, exit
#: position (m), bound (bounding radius, m), landing (first contact with the deck, s), the
#: contact force of the last step (N, ``prev_force``: the implicit normal damping's other forces)
Bodies = namedtuple("Bodies", ["x", "v", "w", "q", "mass", "inertia", "state", "release", "exit_time",
                               "force", "torque", "roll", "fate", "panel", "exit_position", "bound",
                               "landing", "prev_force"])
#: per sphere: its body, body-frame offset (m), radius (m), material, centre x (m), centre at
#: the last rebuild x0 (m), active; ``first[b]:first[b + 1]`` are the spheres of body b
Spheres = namedtuple("Spheres", ["body", "first", "offset", "radius", "material", "x", "x0", "active"])
#: the half pair list (CSR by sphere: start, partner j, contact history: HISTORY values per
#: contact) and the arrays a rebuild writes before it replaces them
Pairs = namedtuple("Pairs", ["start", "j", "history", "new_start", "new_j", "new_history"])
#: planes: a point (m), unit normal, material, vibration A ê (m) and ω (rad/s), springs (m)
Walls = namedtuple("Walls", ["point", "normal", "material", "amplitude", "omega", "history"])
#: the woven-wire deck (dem.core.kernels.mesh): panels' origin, tangent, normal, length (m), the
#: wire pattern ``par``, the screen's ``motion``, its material, per sphere the wire ids and
#: springs of its contacts
Mesh = namedtuple("Mesh", ["origin", "tangent", "normal", "length", "par", "motion", "material", "ids",
                           "history"])
#: per pair of materials: E*, G* (Pa), damping factor, sliding and rolling friction
Materials = namedtuple("Materials", ["estar", "gstar", "damp", "mu", "mur"])
#: the domain (lo, hi in m, periodic per axis), gravity (m/s²), the feed order and the counters
Run = namedtuple("Run", ["lo", "hi", "periodic", "gravity", "feed_order", "counters"])
