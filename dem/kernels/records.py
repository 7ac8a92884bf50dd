"""The named records of arrays that the step's stages take (structure of arrays: each field
its own contiguous array), and the names of its status codes and counters.

Shapes: nb bodies, ns spheres, cap pair slots, nw walls, P panels, C = MAX_WIRE_CONTACTS.
Units SI. Built by ``dem.engine.Engine``; the kernels know these records and numbers only."""
from collections import namedtuple

#: body states
WAITING, ACTIVE, REMOVED = 0, 1, 2
#: status of an ``advance`` call
OK, NAN, OVERLAP, OVERFLOW = 0, 1, 2, 3
#: slots of the ``counters`` array
PAIR_COUNT, FED, REBUILD, REBUILDS, BLOCKED = range(5)
#: columns of a pair's force slot: force on i (N), torque on i, minus the torque on j (N m),
#: rolling-torque capacity on i and on j (N m), overlap / smaller radius
F, TI, TJ, ROLL_I, ROLL_J, RATIO = 0, 3, 6, 9, 10, 11
SLOT = 12

Bodies = namedtuple("Bodies", [
    "x", "v", "w", "q",            # (nb, 3) m, m/s, rad/s; (nb, 4) orientation (w, x, y, z)
    "mass", "inertia",             # (nb,) kg; (nb, 3) principal moments kg m²
    "state", "release",            # (nb,) WAITING | ACTIVE | REMOVED; release time s
    "first_sphere",                # (nb + 1,) spheres of body b: first_sphere[b]:first_sphere[b + 1]
    "force", "torque", "roll",     # (nb, 3) N, N m; (nb,) rolling-torque capacity Σ μ_r F_n R (N m)
    "bound",                       # (nb,) bounding radius m
    "fate", "panel",               # (nb,) 0 on screen, 1 undersize, 2 oversize, 3 lost; panel passed
    "exit_t", "exit_x", "land_t",  # (nb,) s, (nb, 3) m, (nb,) first contact with the deck s
    "fail",                        # (nb,) sphere whose overlap broke the bound, or -1
])
Spheres = namedtuple("Spheres", [
    "body", "offset", "radius", "material",   # (ns,), (ns, 3) body frame m, (ns,) m, (ns,)
    "x", "x0", "active",                      # (ns, 3) m; at the last list build; (ns,) bool
])
Pairs = namedtuple("Pairs", [
    "start", "j", "hist", "shift",            # CSR by i (ns + 1,), (cap,), springs (cap, 3) m, image shift (cap, 3) m
    "new_start", "new_j", "new_hist", "new_shift",   # the list being built
    "slot", "touch",                          # (cap, SLOT) forces of each pair this step; (cap,) in contact
    "body_start", "body_pair",                # per body its pairs in ascending order: 2 p + (0: as i, 1: as j)
])
Walls = namedtuple("Walls", [
    "point", "normal", "material",            # (nw, 3) m at rest, unit (nw, 3), (nw,)
    "amplitude", "omega",                     # (nw, 3) A ê m, (nw,) rad/s
    "hist",                                   # (ns, nw, 3) springs m
])
Mesh = namedtuple("Mesh", [
    "origin", "tangent", "normal", "length",  # (P, 3) m, unit, unit, (P,) m
    "params",                                 # [pitch, wire radius, width, periodic y, s0, y0, discharge x]
    "motion", "material",                     # [A ê_x, A ê_y, A ê_z (m), ω (rad/s)]; material index
    "ids", "hist",                            # (ns, C) wires touched, (ns, C, 3) springs m
    "contact_id", "contact_geo",              # (ns, C), (ns, C, 5) each sphere's wire contacts this step
])
Materials = namedtuple("Materials", ["estar", "gstar", "damp", "mu", "mur"])   # (nm, nm) each
Domain = namedtuple("Domain", ["lo", "hi", "periodic"])                      # (3,) m, m, bool
