"""ft_ompl: failure-tolerant motion planning for kinematically redundant arms, on OMPL.

Pipeline: robot → self-motion manifolds → necessary condition → failure surface → certificate.
See README.md for the map of modules.
"""

__version__ = "0.1.0"

# Compiled kernels are cached per user, never inside the installed package (kernel_cache.py).
from ft_ompl import kernel_cache as _kernel_cache  # noqa: E402

_kernel_cache.configure()
