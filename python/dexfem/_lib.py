"""Loading libdexfem.so and declaring its functions and structs (ctypes).

The structs here mirror include/dexfem/dexfem.h field for field; the
library's dx_api_version() is checked against API_VERSION on load, and
DX_API_VERSION changes whenever a struct or a declaration does.

Where the library comes from, first found:
  1. the environment variable DEXFEM_LIB (a path to libdexfem.so...);
  2. the build folder of this checkout (build/ beside python/, as
     tools/setup.sh makes it);
  3. the installed library, by its soname (libdexfem.so.API_VERSION) on the
     loader's ordinary path (ldconfig, LD_LIBRARY_PATH).
"""
import ctypes as C
import glob
import os

API_VERSION = 2

c_double_p = C.POINTER(C.c_double)
c_int32_p = C.POINTER(C.c_int32)
c_uint32_p = C.POINTER(C.c_uint32)
c_uint8_p = C.POINTER(C.c_uint8)
c_size_p = C.POINTER(C.c_size_t)

ERROR_MESSAGE_MAX = 1024


class dx_error(C.Structure):
    _fields_ = [('status', C.c_int), ('message', C.c_char * ERROR_MESSAGE_MAX)]


class dx_sim_state(C.Structure):
    _fields_ = [('step', C.c_int64), ('time', C.c_double), ('dt', C.c_double),
                ('phase', C.c_int), ('rld', C.c_double), ('tau', C.c_double),
                ('sigma_v', C.c_double), ('box_length', C.c_double), ('box_height', C.c_double),
                ('finished', C.c_bool), ('generation', C.c_uint64),
                ('particles', C.c_size_t), ('contacts', C.c_size_t)]


def _view_fields(spec):
    """ctypes fields of a view: generation and count first, then spec."""
    return [('generation', C.c_uint64), ('count', C.c_size_t)] + spec


class dx_particles_view(C.Structure):
    _fields_ = _view_fields(
        [(n, c_double_p) for n in ('x', 'y', 'theta', 'vx', 'vy', 'omega', 'fx', 'fy', 'torque',
                                   'mass', 'inertia', 'area', 'radius')] +
        [(n, c_int32_p) for n in ('id', 'parent', 'material', 'group')] +
        [('flags', c_uint32_p), ('vert_begin', c_int32_p), ('vert_count', c_int32_p),
         ('vertex_count', C.c_size_t)] +
        [(n, c_double_p) for n in ('lx', 'ly', 'wx', 'wy')])


class dx_contacts_view(C.Structure):
    _fields_ = _view_fields(
        [('i', c_int32_p), ('j', c_int32_p)] +
        [(n, c_double_p) for n in ('nx', 'ny', 'px', 'py', 'area', 'chord', 'fn', 'ft')] +
        [('age', c_int32_p), ('slip', c_uint8_p)])


class dx_cracks_view(C.Structure):
    _fields_ = _view_fields([('point_count', C.c_size_t), ('offset', c_size_p),
                             ('particle', c_int32_p), ('x', c_double_p), ('y', c_double_p)])


class dx_fragments_view(C.Structure):
    _fields_ = _view_fields([('id', c_int32_p), ('parent', c_int32_p), ('flags', c_uint32_p),
                             ('fragments', C.c_int64), ('cracked_pct', C.c_double),
                             ('broken_pct', C.c_double)])


# void (*)(void *user, dx_sim *sim, const double *values, int ncolumns)
ROW_FN = C.CFUNCTYPE(None, C.c_void_p, C.c_void_p, c_double_p, C.c_int)

# name: (restype, argtypes); dx_status is an int
_P = C.c_void_p
_E = C.POINTER(dx_error)
_FUNCTIONS = {
    'dx_api_version': (C.c_int, []),
    'dx_version': (C.c_char_p, []),
    'dx_status_name': (C.c_char_p, [C.c_int]),
    'dx_simd_get': (C.c_int, []),
    'dx_simd_name': (C.c_char_p, [C.c_int]),
    'dx_scene_load': (C.c_int, [C.c_char_p, C.POINTER(C.c_char_p), C.c_int, C.POINTER(_P), _E]),
    'dx_scene_destroy': (None, [_P]),
    'dx_sim_create': (C.c_int, [_P, C.POINTER(_P), _E]),
    'dx_sim_destroy': (None, [_P]),
    'dx_sim_step': (C.c_int, [_P, C.c_int64, _E]),
    'dx_sim_run': (C.c_int, [_P, C.c_double, _E]),
    'dx_sim_request_stop': (None, [_P]),
    'dx_sim_generation': (C.c_uint64, [_P]),
    'dx_sim_world': (_P, [_P]),
    'dx_world_hash': (C.c_uint64, [_P]),
    'dx_sim_get_state': (None, [_P, C.POINTER(dx_sim_state)]),
    'dx_sim_particles': (None, [_P, C.POINTER(dx_particles_view)]),
    'dx_sim_contacts': (None, [_P, C.POINTER(dx_contacts_view)]),
    'dx_sim_cracks': (C.c_int, [_P, C.POINTER(dx_cracks_view), _E]),
    'dx_sim_fragments': (None, [_P, C.POINTER(dx_fragments_view)]),
    'dx_series_ncolumns': (C.c_int, []),
    'dx_series_column': (C.c_char_p, [C.c_int]),
    'dx_sim_series_row': (C.c_int, [_P, c_double_p, C.c_size_t, _E]),
    'dx_sim_set_row_callback': (None, [_P, ROW_FN, _P]),
    'dx_sim_checkpoint': (C.c_int, [_P, C.c_char_p, _E]),
    'dx_sim_restore': (C.c_int, [_P, C.c_char_p, _E]),
}


def _candidates():
    env = os.environ.get('DEXFEM_LIB')
    if env:
        return [env]
    here = os.path.dirname(os.path.abspath(__file__))
    build = os.path.join(os.path.dirname(os.path.dirname(here)), 'build')
    found = sorted(glob.glob(os.path.join(build, 'libdexfem.so.%d*' % API_VERSION)))
    return found[:1] + ['libdexfem.so.%d' % API_VERSION]


def load():
    """The library with its prototypes set; OSError naming what was tried."""
    tried = []
    lib = None
    for path in _candidates():
        try:
            # CDLL (not PyDLL): every call releases the GIL while it runs
            lib = C.CDLL(path)
            break
        except OSError as e:
            tried.append('%s (%s)' % (path, e))
    if lib is None:
        raise OSError('dexfem: cannot load the library; tried ' + '; '.join(tried) +
                      '. Set DEXFEM_LIB to the path of libdexfem.so, or build with tools/setup.sh')
    for name, (res, args) in _FUNCTIONS.items():
        f = getattr(lib, name)
        f.restype, f.argtypes = res, args
    if lib.dx_api_version() != API_VERSION:
        raise OSError('dexfem: %s has API version %d, this module needs %d' %
                      (path, lib.dx_api_version(), API_VERSION))
    lib.path = path
    return lib
