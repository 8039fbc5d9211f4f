"""Leaf helpers of the adaptive time series (ATS) compensator (Chae et al. 2013;
:mod:`rths.blocks.builtin.ats`): the least-squares fit of (a0, a1, a2) over a window, as the
paper's variant does it (:func:`ls3`) and as OpenFresco's Simulink block does it (:func:`gram3_skip`,
:func:`lu3_solve`). Its low-pass filters step with
:func:`rths.blocks.kernels.controllers.ss_output` and ``ss_advance``."""

import math

from . import njit


@njit(cache=True)
def ls3(x0, x1, x2, y, j0, j1, m, out):
    """Least squares of y_j ~ a0 x0_j + a1 x1_j + a2 x2_j over j0 <= j < j1, into ``out`` (``m``: a
    (3, 4) work array).

    The normal equations, with the columns scaled to unit norm (Jacobi), solved by Gaussian
    elimination with partial pivoting. Returns 1, or 0 (``out`` untouched) when the columns are
    (near) linearly dependent or a column is zero.
    """
    g00 = g01 = g02 = g11 = g12 = g22 = 0.0
    b0 = b1 = b2 = 0.0
    for j in range(j0, j1):
        u, v, w, t = x0[j], x1[j], x2[j], y[j]
        g00 += u * u
        g01 += u * v
        g02 += u * w
        g11 += v * v
        g12 += v * w
        g22 += w * w
        b0 += u * t
        b1 += v * t
        b2 += w * t
    if not (g00 > 0.0 and g11 > 0.0 and g22 > 0.0):
        return 0
    s0, s1, s2 = math.sqrt(g00), math.sqrt(g11), math.sqrt(g22)
    # augmented, scaled system [G | b], 3 x 4
    m[0, 0], m[0, 1], m[0, 2], m[0, 3] = 1.0, g01 / (s0 * s1), g02 / (s0 * s2), b0 / s0
    m[1, 0], m[1, 1], m[1, 2], m[1, 3] = g01 / (s0 * s1), 1.0, g12 / (s1 * s2), b1 / s1
    m[2, 0], m[2, 1], m[2, 2], m[2, 3] = g02 / (s0 * s2), g12 / (s1 * s2), 1.0, b2 / s2
    for c in range(3):
        p = c
        for r in range(c + 1, 3):
            if abs(m[r, c]) > abs(m[p, c]):
                p = r
        if abs(m[p, c]) < 1e-12:
            return 0
        if p != c:
            for q in range(4):
                m[c, q], m[p, q] = m[p, q], m[c, q]
        for r in range(c + 1, 3):
            f = m[r, c] / m[c, c]
            for q in range(c, 4):
                m[r, q] -= f * m[c, q]
    a2 = m[2, 3] / m[2, 2]
    a1 = (m[1, 3] - m[1, 2] * a2) / m[1, 1]
    a0 = (m[0, 3] - m[0, 1] * a1 - m[0, 2] * a2) / m[0, 0]
    out[0] = a0 / s0
    out[1] = a1 / s1
    out[2] = a2 / s2
    return 1


@njit(cache=True)
def gram3_skip(x0, x1, x2, y, k, nl, sn, m):
    """The normal equations [X'X | X'y] into ``m`` (3, 4) of the rows j = k - nl + i sn, i = 0, 1, ...
    while i sn < nl (every sn-th of the nl rows before k, oldest first, k itself excluded), a row
    before the run's start (j < 0) being zeros: OpenFresco's tapped delay of nl samples and its
    selector 1:SN:Nl. Sums accumulate oldest row first."""
    g00 = g01 = g02 = g11 = g12 = g22 = 0.0
    b0 = b1 = b2 = 0.0
    i = 0
    while i < nl:
        j = k - nl + i
        if j >= 0:
            u, v, w, t = x0[j], x1[j], x2[j], y[j]
            g00 += u * u
            g01 += u * v
            g02 += u * w
            g11 += v * v
            g12 += v * w
            g22 += w * w
            b0 += u * t
            b1 += v * t
            b2 += w * t
        i += sn
    m[0, 0], m[0, 1], m[0, 2], m[0, 3] = g00, g01, g02, b0
    m[1, 0], m[1, 1], m[1, 2], m[1, 3] = g01, g11, g12, b1
    m[2, 0], m[2, 1], m[2, 2], m[2, 3] = g02, g12, g22, b2


@njit(cache=True)
def lu3_solve(m, out):
    """G x = b for the augmented (3, 4) ``m`` = [G | b] (destroyed), into ``out``: LU with partial
    pivoting (the first largest pivot), no scaling, multipliers by division, b eliminated with the
    rows and the back substitution column by column: the algorithm of MATLAB's square ``G\\b``
    (not its operation order, which rths cannot see).
    Returns 1, or 0 when a pivot is zero or the solution is not finite (``out`` then holds what
    was computed, or is untouched after a zero pivot)."""
    for c in range(3):
        p = c
        for r in range(c + 1, 3):
            if abs(m[r, c]) > abs(m[p, c]):
                p = r
        if p != c:
            for q in range(4):
                m[c, q], m[p, q] = m[p, q], m[c, q]
        piv = m[c, c]
        if piv == 0.0:
            return 0
        for r in range(c + 1, 3):
            f = m[r, c] / piv
            m[r, c] = f
            for q in range(c + 1, 4):
                m[r, q] -= f * m[c, q]
    x2 = m[2, 3] / m[2, 2]
    t0 = m[0, 3] - x2 * m[0, 2]
    t1 = m[1, 3] - x2 * m[1, 2]
    x1 = t1 / m[1, 1]
    x0 = (t0 - x1 * m[0, 1]) / m[0, 0]
    out[0] = x0
    out[1] = x1
    out[2] = x2
    if math.isfinite(x0) and math.isfinite(x1) and math.isfinite(x2):
        return 1
    return 0
