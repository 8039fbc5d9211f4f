"""rths: design, compare and regression-test tracking controllers for real-time hybrid simulation.

The package has two layers (see README, "Architecture"):

* :mod:`rths.kernels` -- numba-only per-step kernels (plant, Kalman update, controllers,
  closed loops). They take float arrays, ints, floats and NamedTuples of numbers, allocate
  nothing per step and report failures as integer status codes.
* the Python API around them (:mod:`rths.plant`, :mod:`rths.nominal`, :mod:`rths.signals`,
  :mod:`rths.indicators`, :mod:`rths.simulate`, :mod:`rths.config`, :mod:`rths.runner`,
  :mod:`rths.cli`), which validates, converts and allocates, then calls a kernel.
"""

__version__ = "0.1.0"
