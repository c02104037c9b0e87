"""The records that the kernels of the step loop take: namedtuples of arrays and scalars,
which numba compiles into plain structs (a field read is a register, not a look-up).

Each record groups what one part of the engine owns:

- :class:`Box`: the geometry of the box and the boundaries in y, with the lengths that
  the kernels derive from it;
- :class:`Kick`: the flow tables and constants of the velocity kick (eq. 2.9 over dt);
- :class:`Stepping`: the constants of a call of the step loop;
- :class:`Rows`: the particle rows;
- :class:`Window`, :class:`Pairs`, :class:`Flags`, :class:`Lattice`: the collision
  window (_window.py) and the lists of one step (_flight.py);
- :class:`Overflow`: the particles that left their window boxes;
- :class:`Events`: the event store;
- :class:`Workspace`: every work array of the step loop, kept between calls.

Records are immutable: a kernel that enlarges an array returns the record rebuilt with
the new array (``_replace`` in Python). Wall units.
"""
from collections import namedtuple

from numba import njit

WALLS = 0           # boundary codes in y: walls at y = d/2 and ly - d/2,
PERIODIC = 1        # periodic,
LEES_EDWARDS = 2    # Lees-Edwards (the image above is shifted by offset(t) in x)

Box = namedtuple("Box", ["lx", "ly", "lz", "ybc", "smax", "ylo", "yhi", "diameter", "d2", "infl", "jump"])
Box.__doc__ = """The box and its boundaries.

lx, ly, lz : float
    Box lengths; x and z are periodic.
ybc : int
    Boundary code in y (WALLS, PERIODIC, LEES_EDWARDS).
smax : int
    0 with walls, else 1: the images in y of a particle are s = -smax..smax.
ylo, yhi : float
    Lowest and highest centre position at walls: d/2 and ly - d/2.
diameter, d2 : float
    Sphere diameter and its square (contact distance squared).
infl : float
    Half a diameter widened by 1e-9 relatively: the inflation of swept boxes.
jump : float
    shear_rate * ly: the velocity of the Lees-Edwards image above, relative to its
    original (0 unless Lees-Edwards).
"""


@njit(cache=True)
def make_box(lx, ly, lz, diameter, ybc, shear_rate):
    """The :class:`Box` of a box of lx x ly x lz with boundary code ``ybc`` in y."""
    return Box(lx, ly, lz, ybc, 0 if ybc == WALLS else 1, 0.5 * diameter, ly - 0.5 * diameter, diameter,
               diameter * diameter, 0.5 * diameter * (1.0 + 1e-9), shear_rate * ly)


Kick = namedtuple("Kick", ["knots", "coef", "lut", "inv", "c_decay", "c_noise", "seed", "words"])
Kick.__doc__ = """The velocity kick of a step (_kicks._kick_rows).

knots, coef, lut, inv
    The flow tables and their look-up table (_flowkernel).
c_decay, c_noise : float
    The scheme's constants (_kicks.scheme_constants).
seed : int
    Key of the random numbers (with the particle and the step).
words : (B, 3, KICK_ROWS + 8) uint64
    Scratch of the passes that kick (_kicks.kick_words): they kick B blocks of rows, in
    parallel with threads; the results do not depend on B.
"""

Stepping = namedtuple("Stepping", ["dt", "collisions", "e_pair", "e_wall", "max_events", "sort_every",
                                   "window_steps"])
Stepping.__doc__ = """The constants of a call of the step loop.

dt : float
    Time step.
collisions : bool
    Whether particles collide with each other.
e_pair, e_wall : float
    Restitution of pair and wall collisions.
max_events : int
    Cap on the collisions processed within one step.
sort_every : int
    Rows reordered in space every this many steps (0: never).
window_steps : int
    Steps served by one collision window at most.
"""

Rows = namedtuple("Rows", ["ids", "pos", "vel", "tref", "cnt"])
Rows.__doc__ = """The particle rows (reordered in space by the step loop).

ids : (N,) int64
    Index of each row's particle in the State.
pos, vel : (N, 3) float64
    Position at time tref and velocity.
tref : (N,) float64
    Time within the step at which pos holds (0 at the start of the flight).
cnt : (N,) int64
    Collisions of each particle: an event is valid while its counters match.
"""

Window = namedtuple("Window", ["wbox", "nw", "outside"])
Window.__doc__ = """Each particle's place in the collision window.

wbox : (N, 6) float64
    Window box (xa, xb, ya, yb, za, zb), in the coordinates of the window's start.
nw : (N, 2) int32
    Periodic wraps in x and z since the window began.
outside : (N,) bool
    Outside the window: its box is wider than a cell, off the lattice, or it crossed a
    y boundary; it is in no pair and is looked up every step.
"""

Pairs = namedtuple("Pairs", ["pairs", "npairs", "adj_start", "adj"])
Pairs.__doc__ = """The pairs of overlapping window boxes.

pairs : (P, 4) int32
    (a, b, image of b in x, in z at the window's start), ``npairs`` rows of them.
npairs : int
    Pairs listed.
adj_start, adj : (N + 1,) int32, (Q, 3) int32
    The same list per particle, both directions: adj[adj_start[i]:adj_start[i + 1]] are
    (partner, image in x, in z) of i.
"""

Flags = namedtuple("Flags", ["escaped", "wflag", "esc", "wcand"])
Flags.__doc__ = """The lists of one step of the flight.

escaped : (N,) bool
    The step box is not inside the window box: looked up in the lattice this step.
wflag : (N,) bool
    May meet a wall in this step (set by the parallel flag pass).
esc : (N,) int32
    The escaped particles, then the contained ones whose y images are looked up.
wcand : (N,) int32
    The wall candidates.
"""

Lattice = namedtuple("Lattice", ["cstart", "ent", "ek", "grid"])
Lattice.__doc__ = """The lattice of the window boxes: one entry per particle, in the cell of its box's
lower corner.

cstart : (C + 1,) int32
    Entries of cell c are ent[cstart[c]:cstart[c + 1]].
ent : (N,) int32
    Row of each entry.
ek : (N, 4) int32
    Each entry's lower corner cell (kx, ky, kz) and widths (bits 0-2: 2 cells in x, y, z;
    bit 3: outside the window).
grid : (9,) float64
    (nx, ny, nz, 1/cx, 1/cy, 1/cz, lowest y of the lattice, lowest and highest y of the
    window boxes), read and written by the names :data:`GRID_NX` ... :data:`GRID_YBOX_HI`
    (numba freezes them as constants; a kernel may write the array, not a tuple's field).
"""

#: Entries of ``Lattice.grid``: cell counts, inverse cell sizes (cells per unit length), the
#: lowest y of the lattice, and the lowest and highest y of the window boxes.
(GRID_NX, GRID_NY, GRID_NZ, GRID_INV_CX, GRID_INV_CY, GRID_INV_CZ, GRID_Y0, GRID_YBOX_LO,
 GRID_YBOX_HI) = range(9)

Overflow = namedtuple("Overflow", ["head", "nodes", "orng", "touched", "touched_count", "flag", "listed",
                                   "meta"])
Overflow.__doc__ = """The particles whose flight left their window boxes within a step.

head : (C,) int32
    First overflow node of each cell (-1: none).
nodes : (M, 4) int32
    (particle, kx, kz of the cell unwrapped, next node).
orng : (N, 6) int32
    Cell ranges (lower, upper per axis) of each particle's nodes (upper < lower: none).
touched, touched_count : (C,) int32, (1,) int64
    Cells whose head was set, and their number (reset at the start of the next step).
flag, listed : (N,) bool, (N,) int32
    In the linear overflow list (nodes not possible), and that list.
meta : (3,) int64
    Lengths of the linear list, of the nodes, and of the touched cells of this step.
"""

Events = namedtuple("Events", ["ev", "evt", "ht", "hi", "meta"])
Events.__doc__ = """The event store: events and the heap that orders them.

ev : (E, 8) int64
    (a, b (-1: wall), image s in y, mx, mz, counters of a and b, tie-break key): the
    columns :data:`EV_A` ... :data:`EV_KEY`.
evt : (E,) float64
    Event times.
ht, hi : (E,) float64
    Heap of (time, event row).
meta : (META_SIZE,) int64
    The store's counters (_events: STORED, QUEUED, FULL) and where the flight stands
    (_flight).
"""

#: Columns of ``Events.ev``: the particles a and b (-1: a wall), the image of b (s in y, mx
#: and mz in x and z), the collision counters of a and b when the event was predicted (a
#: stale event has other counters), and the key that orders equal times.
EV_A, EV_B, EV_IMAGE, EV_MX, EV_MZ, EV_COUNT_A, EV_COUNT_B, EV_KEY = range(8)

WORKSPACE = ("ids", "wall_hits", "tref", "cnt", "klo", "khi", "cstart", "ent", "ek", "ovf_flag", "ovf_list",
             "ovf_meta", "wbox", "ebox", "nw", "outside", "escaped", "wflag", "esc", "wcand", "adj_start",
             "grid", "window", "head", "nodes", "orng", "touched", "touched_count", "sort_cells", "sort_dims",
             "sorted_once", "ev_meta", "pairs", "adj", "ev", "evt", "ht", "hi")
Workspace = namedtuple("Workspace", WORKSPACE)
Workspace.__doc__ = """The work arrays of the step loop (_stepper.new_workspace).

The fields of :class:`Rows`, :class:`Window`, :class:`Pairs`, :class:`Flags`,
:class:`Lattice`, :class:`Overflow` (``ovf_flag``, ``ovf_list``, ``ovf_meta``) and
:class:`Events` (``ev_meta``), and:

wall_hits : (N,) int64
    Wall collisions of each particle without collisions between particles (one row
    otherwise).
klo, khi : (N, 3) int32
    Lower and upper cells of each window box (with threads, views of the memory of
    ``ebox``: they are read before ``ebox`` is written).
ebox : (N, 6) float64
    The window boxes in entry order (for the parallel scan).
window : (2,) int64
    (pairs listed, steps left) of the collision window between calls.
sort_cells, sort_dims : int64
    Counting sort of the rows in space: cell counts and the lattice (nx, ny, nz).
sorted_once : (1,) int64
    1 once the rows were sorted: ``ids`` then holds the order of the last sort.

``pairs``, ``adj``, ``ev``, ``evt``, ``ht`` and ``hi`` are enlarged by the step loop when
full; it returns them as :class:`Grown`.
"""

Grown = namedtuple("Grown", ["pairs", "adj", "ev", "evt", "ht", "hi"])
Grown.__doc__ = """The work arrays that the step loop enlarges, as it leaves them (their
fields in :class:`Workspace` are replaced by these)."""
