"""How coverplan's numba kernels compile, where they are cached, and the warm-up that compiles them beside a plan.

- :mod:`~coverplan.jit.compile`: ``njit`` with the cache named by the kernels' source digest;
- :mod:`~coverplan.jit.cache`: a writable cache folder for every install, and whether the kernels are cached;
- :mod:`~coverplan.jit.warmup`: a second process (``python -m coverplan.jit``) that compiles the joint search's
  kernels while the planning compiles the split and the tour.

This face imports nothing: :mod:`coverplan` sets the cache folder before numba is first imported.
"""
