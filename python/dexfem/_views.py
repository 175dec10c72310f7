"""Read-only numpy views of the engine's arrays.

Each attribute of a view is a numpy array over the engine's own buffer (no
copy), made read-only.  The view remembers the simulation's generation at
which it was made and checks it at every attribute access: after a step or
a restore the engine may have moved or freed the buffers, so a stale view
raises StaleView instead of reading freed memory.  An array taken out of a
view is not checked (numpy cannot be told): copy it (`.copy()`) to keep it
past the next step.
"""
import ctypes as C

import numpy as np

from . import _lib


class Error(Exception):
    """A failing engine call: status (the engine's status name, e.g.
    'scene error') and message (the engine's message)."""

    def __init__(self, status, message):
        super().__init__('%s: %s' % (status, message) if message else status)
        self.status = status
        self.message = message


class StaleView(Error):
    """A view used after the simulation moved on (its generation changed)."""


def _array(ptr, n):
    """A read-only numpy array over n items at the ctypes pointer ptr."""
    if n == 0 or not ptr:
        a = np.empty(0, dtype=np.dtype(ptr._type_))
    else:
        a = np.ctypeslib.as_array(ptr, shape=(n,))
    a.flags.writeable = False
    return a


class _View:
    """Base of the views: _fields maps an attribute to its length field."""
    _fields = {}
    _struct = None

    def __init__(self, sim, struct):
        self._sim = sim
        self._s = struct
        self._cache = {}

    @property
    def generation(self):
        return self._s.generation

    @property
    def stale(self):
        return self._sim.generation != self._s.generation

    def _check(self):
        if self.stale:
            raise StaleView('stale view',
                            'made at generation %d, the simulation is at %d (a step or a '
                            'restore since): take a new view' %
                            (self._s.generation, self._sim.generation))

    def __len__(self):
        self._check()
        return self._s.count

    def __getattr__(self, name):
        # only for the array fields (the others are real attributes)
        fields = type(self)._fields
        if name not in fields:
            raise AttributeError(name)
        self._check()
        a = self._cache.get(name)
        if a is None:
            length = fields[name]
            n = length(self._s) if callable(length) else getattr(self._s, length)
            a = self._cache[name] = _array(getattr(self._s, name), n)
        return a

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(type(self)._fields))

    def __repr__(self):
        return '<dexfem %s: %d at generation %d%s>' % (
            type(self).__name__, self._s.count, self._s.generation, ' (stale)' if self.stale else '')


def _fields_of(struct, length, skip=('generation', 'count')):
    return {n: length for n, t in struct._fields_
            if n not in skip and isinstance(t, type) and issubclass(t, C._Pointer)}


class Particles(_View):
    """Particles, walls included (flags & WALL); x, y, theta, vx, ... as in
    dx_particles_view (m, rad, m/s, N, kg); lx, ly, wx, wy are vertices
    (vertex_count of them), vert_begin/vert_count index them."""
    _fields = dict(_fields_of(_lib.dx_particles_view, 'count'),
                   lx='vertex_count', ly='vertex_count', wx='vertex_count', wy='vertex_count')

    @property
    def vertex_count(self):
        self._check()
        return self._s.vertex_count


class Contacts(_View):
    """Contacts: i, j (particle indices), nx, ny, px, py, area, chord, fn, ft (N), age, slip."""
    _fields = _fields_of(_lib.dx_contacts_view, 'count')


class Cracks(_View):
    """Crack polylines in world coordinates: line l is points
    offset[l] .. offset[l+1]-1 of x, y (m); particle[l] is the particle's id."""
    _fields = dict(particle='count', x='point_count', y='point_count',
                   offset=lambda s: s.count + 1 if s.count else 0)

    @property
    def point_count(self):
        self._check()
        return self._s.point_count

    def lines(self):
        """The lines as a list of (particle id, n x 2 array) pairs (copies)."""
        off, x, y, pid = self.offset, self.x, self.y, self.particle
        return [(int(pid[l]), np.column_stack((x[off[l]:off[l + 1]], y[off[l]:off[l + 1]])))
                for l in range(len(pid))]


class Fragments(_View):
    """id, parent, flags per particle (a fragment has flags & FRAGMENT and
    parent >= 0) and the totals fragments, cracked_pct, broken_pct."""
    _fields = _fields_of(_lib.dx_fragments_view, 'count')

    @property
    def fragments(self):
        self._check()
        return self._s.fragments

    @property
    def cracked_pct(self):
        self._check()
        return self._s.cracked_pct

    @property
    def broken_pct(self):
        self._check()
        return self._s.broken_pct
