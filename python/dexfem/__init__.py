"""dexfem from Python: the engine's shared library through ctypes (no
compiled extension), its arrays as read-only numpy views.

    import dexfem
    sim = dexfem.Simulation("scenes/direct-shear-small.json",
                            set={"breakage.enabled": False})
    sim.run(until_rld=0.05)
    sim.particles.x, sim.contacts.fn, sim.series["tau"]

The library is found through DEXFEM_LIB, the checkout's build/ folder, or
the installed libdexfem.so (dexfem/_lib.py).  docs/python.md has the rest.
"""
from ._views import Error, StaleView
from .simulation import PHASES, Interrupted, Simulation, State, lib

# particle flags (DX_PARTICLE_* of include/dexfem/dexfem.h)
WALL, SERVO, BREAKABLE, CRACKED, FRAGMENT, UPPER = 0x01, 0x02, 0x04, 0x08, 0x10, 0x20


def version():
    """The library's version string."""
    return lib().dx_version().decode()


def api_version():
    """The library's DX_API_VERSION (checked against the module's on load)."""
    return lib().dx_api_version()


def simd():
    """The process-wide SIMD level the kernels run at ('none', 'avx2', 'avx512')."""
    return lib().dx_simd_name(lib().dx_simd_get()).decode()


__all__ = ['Simulation', 'State', 'Error', 'StaleView', 'Interrupted', 'PHASES', 'WALL', 'SERVO',
           'BREAKABLE', 'CRACKED', 'FRAGMENT', 'UPPER', 'version', 'api_version', 'simd', 'lib']
