"""Numba kernels. Nothing here validates input: the Python API in :mod:`rths` does that.

Every kernel is ``@njit(cache=True)`` and chooses its variant by an integer code, so a new
process loads the compiled code from the cache instead of recompiling.
"""
