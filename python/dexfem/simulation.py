"""The Simulation class: a scene loaded with overrides, stepped or run
through its protocol, read through views, its series rows collected."""
import ctypes as C
import json
import os
import signal
import threading
from collections import namedtuple

import numpy as np

from . import _lib
from ._views import Contacts, Cracks, Error, Fragments, Particles, StaleView  # noqa: F401

PHASES = ('generation', 'compaction', 'relaxation', 'confinement', 'shearing', 'free')
# dx_status values the module tells apart (include/dexfem/dexfem.h)
_OK, _INTERRUPTED = 0, 9

_lib_handle = None


def lib():
    """The loaded library (loaded on first use)."""
    global _lib_handle
    if _lib_handle is None:
        _lib_handle = _lib.load()
    return _lib_handle


class Interrupted(Error):
    """A run stopped by Simulation.stop() (from another thread); Ctrl-C
    raises KeyboardInterrupt instead."""


def _raise(status, err):
    name = lib().dx_status_name(status).decode()
    msg = err.message.decode(errors='replace')
    raise (Interrupted if status == _INTERRUPTED else Error)(name, msg)


def _assignment(key, value):
    """One --set assignment: strings as given (a bare word is a string to
    the engine, JSON text is parsed), everything else as JSON."""
    return '%s=%s' % (key, value if isinstance(value, str) else json.dumps(value))


State = namedtuple('State', 'step time dt phase rld tau sigma_v box_length box_height '
                            'finished generation particles contacts')


class Simulation:
    """A simulation of a scene file.

    sim = Simulation("scenes/direct-shear-small.json", set={"breakage.enabled": False})
    sim.run(until_rld=0.05)        # or sim.run() to the end, sim.step(1000)
    sim.particles.x, sim.contacts.fn, sim.series["tau"]

    set: {key.path: value} overrides (as `dexfem run --set`); overrides: more
    as "key.path=value" strings.  Errors raise dexfem.Error with the
    engine's message.  Not for use by two threads at once (stop() excepted);
    two Simulation objects are independent and may run on two threads.
    """

    def __init__(self, scene, set=None, overrides=()):
        self._lib = lib()
        self._scene = C.c_void_p()
        self._sim = C.c_void_p()
        sets = [_assignment(k, v) for k, v in (set or {}).items()] + list(overrides)
        arr = (C.c_char_p * max(1, len(sets)))(*[s.encode() for s in sets])
        self._call(self._lib.dx_scene_load, os.fsencode(scene), arr, len(sets),
                   C.byref(self._scene))
        # on failure close() (from __del__) frees the scene
        self._call(self._lib.dx_sim_create, self._scene, C.byref(self._sim))
        ncol = self._lib.dx_series_ncolumns()
        self.columns = [self._lib.dx_series_column(k).decode() for k in range(ncol)]
        # the rows the engine hands out, as tuples; the callback holds the
        # list, not self, so no reference cycle keeps a simulation alive
        rows = self.rows = []
        self._row_fn = _lib.ROW_FN(lambda user, sim, values, n: rows.append(tuple(values[:n])))
        self._lib.dx_sim_set_row_callback(self._sim, self._row_fn, None)

    # ---- lifetime
    def close(self):
        """Frees the simulation and its scene (views become unusable)."""
        if getattr(self, '_sim', None):
            self._lib.dx_sim_destroy(self._sim)
            self._sim = C.c_void_p()
        if getattr(self, '_scene', None):
            self._lib.dx_scene_destroy(self._scene)
            self._scene = C.c_void_p()

    def __del__(self):
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _handle(self):
        if not self._sim:
            raise Error('closed', 'the simulation was closed')
        return self._sim

    # ---- stepping
    def step(self, n=1):
        """Advances n steps, whatever the protocol's phase."""
        self._long_call(self._lib.dx_sim_step, C.c_int64(int(n)))

    def run(self, until_rld=None):
        """Runs the protocol to the first step at RLD >= until_rld (a
        fraction: 0.05 = 5 %), or to its end (None): the steps `dexfem run`
        makes.  A scene without a shear box runs to its end (until_rld None).

        The engine runs in a worker thread with the GIL released (ctypes
        releases it for every foreign call), so other Python threads go on.
        Called from the main thread, run() sets a SIGINT handler for its
        duration (the previous one restored after): Ctrl-C asks the engine
        to stop at its next step and KeyboardInterrupt is raised once it has
        (the simulation is consistent and may be run further)."""
        self._long_call(self._lib.dx_sim_run, C.c_double(-1.0 if until_rld is None else until_rld))

    def stop(self):
        """Asks a running step()/run() (in another thread) to stop: it
        raises dexfem.Interrupted.  Safe from any thread."""
        if self._sim:
            self._lib.dx_sim_request_stop(self._sim)

    def _long_call(self, fn, arg):
        sim = self._handle()
        if threading.current_thread() is not threading.main_thread():
            return self._call(fn, sim, arg)  # no signals here: a plain call
        err = _lib.dx_error()
        out = {}
        sigint = []

        def work():
            out['st'] = fn(sim, arg, C.byref(err))

        def on_sigint(signum, frame):
            # the engine sees the flag before its next step
            sigint.append(signum)
            self._lib.dx_sim_request_stop(sim)

        old = signal.signal(signal.SIGINT, on_sigint)
        try:
            worker = threading.Thread(target=work, name='dexfem-run', daemon=True)
            worker.start()
            try:
                # short waits: the handler runs in this thread between them
                while worker.is_alive():
                    worker.join(0.05)
            except BaseException:
                # anything else raised here: stop the engine before leaving
                self._lib.dx_sim_request_stop(sim)
                worker.join()
                raise
        finally:
            signal.signal(signal.SIGINT, old)
        st = out.get('st', _OK)
        if st == _INTERRUPTED and sigint:
            raise KeyboardInterrupt('dexfem: stopped at step %d' % self.state.step)
        if st != _OK:
            _raise(st, err)

    # ---- state
    @property
    def generation(self):
        """Advances at every step and restore: views of another are stale."""
        return self._lib.dx_sim_generation(self._handle())

    @property
    def hash(self):
        """dx_world_hash of the dynamic state (equal: bitwise-equal states)."""
        return self._lib.dx_world_hash(self._lib.dx_sim_world(self._handle()))

    @property
    def state(self):
        """A State: step, time (s), dt (s), phase (name), rld (fraction), tau
        and sigma_v (Pa), box_length, box_height (m), finished, generation,
        particles, contacts."""
        s = _lib.dx_sim_state()
        self._lib.dx_sim_get_state(self._handle(), C.byref(s))
        phase = PHASES[s.phase] if 0 <= s.phase < len(PHASES) else str(s.phase)
        return State(s.step, s.time, s.dt, phase, s.rld, s.tau, s.sigma_v, s.box_length,
                     s.box_height, bool(s.finished), s.generation, s.particles, s.contacts)

    # ---- views
    def _view(self, cls, struct, fill, checked=False):
        v = struct()
        if checked:  # the call can fail (dx_status)
            self._call(fill, self._handle(), C.byref(v))
        else:
            fill(self._handle(), C.byref(v))
        return cls(self, v)

    particles = property(lambda self: self._view(Particles, _lib.dx_particles_view,
                                                 self._lib.dx_sim_particles),
                         doc='The particles (walls included) as a Particles view.')
    contacts = property(lambda self: self._view(Contacts, _lib.dx_contacts_view,
                                                self._lib.dx_sim_contacts),
                        doc='The contacts as a Contacts view.')
    cracks = property(lambda self: self._view(Cracks, _lib.dx_cracks_view,
                                              self._lib.dx_sim_cracks, checked=True),
                      doc='The crack lines (world frame) as a Cracks view.')
    fragments = property(lambda self: self._view(Fragments, _lib.dx_fragments_view,
                                                 self._lib.dx_sim_fragments),
                         doc='The fragments and breakage totals as a Fragments view.')

    # ---- series
    @property
    def series(self):
        """The rows collected so far (one per series row of every step() and
        run() call: the rows of series.csv), as {column: numpy array}."""
        a = np.array(self.rows, dtype=float).reshape(len(self.rows), len(self.columns))
        return {name: a[:, k] for k, name in enumerate(self.columns)}

    def row(self):
        """The series row of the current state, as {column: value}."""
        v = (C.c_double * len(self.columns))()
        self._call(self._lib.dx_sim_series_row, self._handle(), v, len(self.columns))
        return dict(zip(self.columns, v))

    # ---- checkpoints
    def checkpoint(self, path):
        """Writes the whole dynamic state to path (atomically)."""
        self._call(self._lib.dx_sim_checkpoint, self._handle(), os.fsencode(path))

    def restore(self, path):
        """Restores a checkpoint of a simulation of the same scene (views
        become stale; the rows collected so far are kept)."""
        self._call(self._lib.dx_sim_restore, self._handle(), os.fsencode(path))

    @staticmethod
    def _call(fn, *args):
        """fn(*args, &error), raising dexfem.Error on failure."""
        err = _lib.dx_error()
        st = fn(*args, C.byref(err))
        if st != _OK:
            _raise(st, err)

    def __repr__(self):
        if not self._sim:
            return '<dexfem.Simulation (closed)>'
        s = self.state
        return '<dexfem.Simulation step %d, %s, RLD %.4g>' % (s.step, s.phase, s.rld)
