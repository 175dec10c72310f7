# Reference kernels, the dispatcher and the broad phase are built once;
# the fast kernels once per SIMD variant (see the top meson.build).
dx_kernel_ref_src = files('dispatch.c', 'transform_ref.c', 'narrow_ref.c', 'narrow_cached_ref.c',
                          'forces_ref.c', 'contact_ref.c',
                          'reduce_ref.c', 'integrate_ref.c', 'advance_ref.c', 'broad_ref.c', 'broad_embree.c')
dx_kernel_fast_src = files('transform_fast.c', 'narrow_fast.c', 'forces_fast.c', 'reduce_fast.c',
                           'integrate_fast.c', 'contact_fast.c', 'advance_fast.c')
