"""Leaf helpers of the controllers (model-spec 3.2-3.3): the regressor, and a discrete
state-space model's output and step (the additive-error controllers' nominal simulator, the ATS
compensator's filters). The controllers' steps (:mod:`rths.blocks.builtin.controllers`) are
written into the composed loop; helpers with one to four arrays, like these, cost nothing
measurable as calls.
"""

from . import njit


@njit(cache=True, inline="always")
def _fill_regressor(h, dc, first):
    # h[j] = dc[first - j], zero before the start
    for j in range(h.shape[0]):
        i = first - j
        h[j] = dc[i] if i >= 0 else 0.0


@njit(cache=True, inline="always")
def ss_output(Cn, z):
    """y_k = C z_k of a discrete state-space model without feedthrough (the nominal simulator of
    the additive-error controllers, the ATS compensator's filters)."""
    acc = 0.0
    for i in range(z.shape[0]):
        acc += Cn[i] * z[i]
    return acc


@njit(cache=True, inline="always")
def ss_advance(An, Bn, z, z_next, u):
    """z_k+1 = A z_k + B u_k, in place (``z_next``: work)."""
    n = z.shape[0]
    for i in range(n):
        acc = Bn[i] * u
        for j in range(n):
            acc += An[i, j] * z[j]
        z_next[i] = acc
    for i in range(n):
        z[i] = z_next[i]
