"""Inverse model (rths.nominal.im_weights + rths.blocks.kernels.inverse_model.im_apply) and the
nominal-model helpers of rths.nominal, against analytic results and spec 3.1-3.2 numbers.

Exact facts about backward differences used below (nabla_L t_k = t_k - t_{k-L}, Delta = L/fs):

* nabla^j / Delta^j = D^j f(Delta D)^j with f(x) = (1 - e^-x)/x = sum_m (-x)^m/(m+1)!, so for a
  polynomial the expansion terminates and the differences are known exactly;
* in particular, for a polynomial of degree j the j-th difference is j! a_j Delta^j, and for
  degree j+1 it is Delta^j p^(j)(t - j Delta/2): exact at the stencil's centre, not at t.
"""

from fractions import Fraction
from math import comb, factorial

import numpy as np
import pytest
from naive import NaiveZohModel, im_naive, inverse_coeffs_naive
from numpy.polynomial import Polynomial
from scipy import signal as sps

from rths.blocks.kernels.inverse_model import im_apply
from rths.nominal import PAPER_TABLE4, ExplicitNominal, im_weights, inverse_coefficients, zoh_state_space

FS = 1024.0


def im_sequence(c, L, seq, fs=FS):
    w = im_weights(np.asarray(c, float), fs, L)
    return np.array([im_apply(w, L, seq, k) for k in range(len(seq))])


def unit(j, n):
    c = np.zeros(n + 1)
    c[j] = 1.0
    return c


# ----------------------------------------------------------------------------------------------
# spec 3.1 numbers
# ----------------------------------------------------------------------------------------------

SPEC_C_TABLE = {
    1: [0.93218, 0.020551],
    2: [1.00030, 0.020320, 1.00796e-4],
    3: [1.00026, 0.020583, 1.00699e-4, 1.31857e-7],
    4: [1.0, 0.020572, 1.00803e-4, 1.31861e-7, 5.01756e-11],
}


def sig_unit(x, sig=5):
    """One unit in the ``sig``-th significant digit of x."""
    return 10.0 ** (np.floor(np.log10(abs(x))) - (sig - 1))


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_inverse_coefficients_reproduce_spec_table(order):
    c = inverse_coefficients(*PAPER_TABLE4[order])
    assert len(c) == order + 1
    # within one unit of the 5th significant digit: the table truncates rather than rounds in one
    # place (order 2: c_1 = 201.6/9921 = 0.02032053 is printed 0.020320)
    for got, ref in zip(c, SPEC_C_TABLE[order]):
        assert abs(got - ref) <= sig_unit(ref), (got, ref)
    # and the naive twin's reading of the same TF
    np.testing.assert_allclose(c, inverse_coeffs_naive(*PAPER_TABLE4[order]), rtol=1e-15)


def test_explicit_nominal_non_monic_denominator():
    """2/(3 s^2 + 6 s + 9) = (2/3)/(s^2 + 2 s + 3): c = [3, 2, 1] / (2/3) = [4.5, 3, 1.5].

    Through the config path (ExplicitNominal normalises numerator and denominator) it is right.
    """
    num, den = ExplicitNominal(numerator=[2.0], denominator=[3.0, 6.0, 9.0]).transfer_function()
    np.testing.assert_allclose(inverse_coefficients(num, den), [4.5, 3.0, 1.5], rtol=1e-15)


def test_inverse_coefficients_of_a_non_monic_denominator():
    """The public helper called directly with a non-monic denominator."""
    np.testing.assert_allclose(inverse_coefficients([2.0], [3.0, 6.0, 9.0]), [4.5, 3.0, 1.5], rtol=1e-15)


def test_im_weights_spec_values_g02_1024hz_L1():
    c = inverse_coefficients(*PAPER_TABLE4[2])
    w = im_weights(c, FS, 1)
    np.testing.assert_allclose(w, [127.50, -232.19, 105.69], atol=0.005)
    assert w.sum() == pytest.approx(1.0003, abs=5e-5)
    assert w.sum() == pytest.approx(c[0], rel=1e-12)  # a constant goes through as c_0 t


def test_im_weights_equal_paper_eq26_with_L5():
    """Eq. 26 with theta = (1.79e4, 187.4, 1.782e4) and Delta t = 5/1024 s."""
    th1, th2, th3 = 1.79e4, 187.4, 1.782e4
    dt = 5 / 1024
    eq26 = [(1 + th2 * dt + th3 * dt**2) / (th1 * dt**2), (-2 - th2 * dt) / (th1 * dt**2), 1 / (th1 * dt**2)]
    w = im_weights(inverse_coefficients([th1], [1.0, th2, th3]), FS, 5)
    np.testing.assert_allclose(w, eq26, rtol=1e-13)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_im_weights_are_binomial_differences(order):
    """w_i = sum_{j>=i} c_j (-1)^i binom(j, i) / Delta^j written out with exact fractions."""
    c = inverse_coefficients(*PAPER_TABLE4[order])
    for L in (1, 5):
        delta = Fraction(L) / Fraction(1024)
        ref = [float(sum(Fraction(c[j]) * (-1) ** i * comb(j, i) / delta**j for j in range(i, order + 1)))
               for i in range(order + 1)]
        np.testing.assert_allclose(im_weights(c, FS, L), ref, rtol=1e-13)


# ----------------------------------------------------------------------------------------------
# im_apply against the naive finite differences
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2, 3, 4])
@pytest.mark.parametrize("L", [1, 3, 5])
def test_im_apply_matches_naive_differences(order, L, rng):
    """Random sequence, every tick incl. the start (history before tick 0 is zero): 1e-12 relative."""
    c = inverse_coefficients(*PAPER_TABLE4[order])
    seq = rng.normal(scale=5e-3, size=80)
    got = im_sequence(c, L, seq)
    ref = np.array([im_naive(seq, k, c, L, FS) for k in range(len(seq))])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)))
    # tick 0 only sees seq[0]: u_0 = w_0 seq_0
    assert got[0] == pytest.approx(im_weights(c, FS, L)[0] * seq[0], rel=1e-14)


# ----------------------------------------------------------------------------------------------
# exact results on polynomials
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("j", [1, 2, 3, 4])
@pytest.mark.parametrize("L", [1, 5])
def test_jth_difference_of_degree_j_and_j_plus_1_polynomials(j, L, rng):
    """c = e_j: degree j gives j! a_j exactly; degree j+1 gives p^(j) at t_k - j Delta/2 exactly.

    The polynomial is written in tau = (t - t_mid)/Delta with O(1) coefficients (|tau| <= 10) so
    that the round-off of the j-th difference stays ~1e-10 relative; tolerance 1e-7.
    """
    delta = L / FS
    k = np.arange(20 * L + 1)
    t = k / FS
    t_mid = t[len(t) // 2]
    start = j * L  # ticks from which the whole stencil lies at t >= 0
    for deg in (j, j + 1):
        b = rng.uniform(0.5, 1.5, size=deg + 1) * rng.choice([-1.0, 1.0], size=deg + 1)
        p = Polynomial(b, domain=[t_mid - delta, t_mid + delta], window=[-1.0, 1.0])  # p(t) = sum b_m tau^m
        got = im_sequence(unit(j, j), L, p(t))[start:]
        if deg == j:
            ref = np.full(len(got), factorial(j) * b[j] / delta**j)
        else:
            ref = p.deriv(j)(t[start:] - j * delta / 2)
        np.testing.assert_allclose(got, ref, rtol=1e-7, atol=1e-7 * np.max(np.abs(ref)))


def _series_f_power(j, terms):
    """Coefficients of f(x)^j, f(x) = (1 - e^-x)/x, as exact fractions (lowest power first)."""
    f = [Fraction((-1) ** m, factorial(m + 1)) for m in range(terms)]
    out = [Fraction(1)] + [Fraction(0)] * (terms - 1)
    for _ in range(j):
        out = [sum(out[a] * f[m - a] for a in range(m + 1)) for m in range(terms)]
    return out


@pytest.mark.parametrize("order", [2, 4])
@pytest.mark.parametrize("L", [1, 5])
def test_im_of_a_polynomial_is_exact_via_operator_series(order, L, rng):
    """u_k = sum_j c_j sum_m g_{j,m} Delta^m p^(j+m)(t_k), g = coefficients of f(x)^j (exact).

    A degree-6 polynomial in t with O(1) derivatives of every order up to 6.
    """
    c = inverse_coefficients(*PAPER_TABLE4[order])
    delta = L / FS
    p = Polynomial(rng.uniform(-1, 1, size=7))
    t = np.arange(200) / FS
    got = im_sequence(c, L, p(t))[order * L:]
    tt = t[order * L:]
    ref = np.zeros_like(tt)
    for j in range(order + 1):
        g = _series_f_power(j, 7)
        for m in range(7 - j):
            ref += c[j] * float(g[m]) * delta**m * p.deriv(j + m)(tt)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))
    # and the analytic continuous-time inverse is NOT reproduced exactly (first-order error)
    cont = sum(c[j] * p.deriv(j)(tt) for j in range(order + 1))
    assert np.max(np.abs(got - cont)) > 1e-6 * np.max(np.abs(ref))


# ----------------------------------------------------------------------------------------------
# a low-frequency sine: O(Delta) against the continuous inverse, O(Delta^2) at the shifted points
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("order", [2, 4])
def test_sine_first_order_accuracy(order):
    """1 Hz sine: relative error < 1e-3 against sum_j c_j d^j/dt^j sin (first order: doubling
    L doubles it, ratio in [1.9, 2.1]); against the j-th derivative taken at t - j Delta/2 the
    error is < 1e-6 and second order (ratio in [3.8, 4.2])."""
    c = inverse_coefficients(*PAPER_TABLE4[order])
    w0 = 2 * np.pi * 1.0
    t = np.arange(2048) / FS
    seq = np.sin(w0 * t)
    errs, errs_shifted = [], []
    for L in (1, 2):
        delta = L / FS
        u = im_sequence(c, L, seq)[200:]
        tt = t[200:]
        exact = sum(c[j] * w0**j * np.sin(w0 * tt + j * np.pi / 2) for j in range(order + 1))
        shifted = sum(c[j] * w0**j * np.sin(w0 * (tt - j * delta / 2) + j * np.pi / 2) for j in range(order + 1))
        amp = np.max(np.abs(exact))
        errs.append(np.max(np.abs(u - exact)) / amp)
        errs_shifted.append(np.max(np.abs(u - shifted)) / amp)
    assert errs[0] < 1e-3
    assert 1.9 < errs[1] / errs[0] < 2.1
    assert errs_shifted[0] < 1e-6
    assert 3.8 < errs_shifted[1] / errs_shifted[0] < 4.2


# ----------------------------------------------------------------------------------------------
# nominal model discretisation (spec 3.2, paper eq. 27)
# ----------------------------------------------------------------------------------------------


def _ss_to_tf(A, B, C):
    num, den = sps.ss2tf(A, B.reshape(-1, 1), C.reshape(1, -1), np.zeros((1, 1)))
    return np.ravel(num), np.ravel(den)


def test_zoh_g02_at_1024hz_spec_numbers():
    """(0.0044315 z + 0.0041500) / (z^2 - 1.8127092 z + 0.8212933)."""
    num, den = _ss_to_tf(*zoh_state_space(*PAPER_TABLE4[2], FS))
    assert abs(num[0]) < 1e-15  # strictly proper
    np.testing.assert_allclose(num[1:], [0.0044315, 0.0041500], atol=5e-8)
    np.testing.assert_allclose(den, [1.0, -1.8127092, 0.8212933], atol=5e-8)


def test_zoh_eq27_check():
    """c2d(1.79e4/(s^2+187.4s+1.782e4), 1/1024, zoh) = (0.0080z+0.0076)/(z^2-1.8173z+0.8328)."""
    num, den = _ss_to_tf(*zoh_state_space([1.79e4], [1.0, 187.4, 1.782e4], FS))
    np.testing.assert_allclose(num[1:], [0.0080, 0.0076], atol=5e-5)
    np.testing.assert_allclose(den, [1.0, -1.8173, 0.8328], atol=5e-5)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_zoh_matches_matrix_exponential_twin(order, rng):
    """Same discrete TF as the naive expm discretisation; unit DC gain where G0(0) = 1; the
    step response at the samples equals the continuous step response (ZOH is exact for steps)."""
    num, den = PAPER_TABLE4[order]
    A, B, C = zoh_state_space(num, den, FS)
    n1, d1 = _ss_to_tf(A, B, C)
    n2, d2 = NaiveZohModel(num, den, FS).transfer_function()
    np.testing.assert_allclose(d1, d2, rtol=0, atol=1e-10)
    np.testing.assert_allclose(n1, n2, rtol=0, atol=1e-10 * np.max(np.abs(n2)))
    # discrete DC gain equals the continuous b0 / a0
    assert np.sum(n1) / np.sum(d1) == pytest.approx(num[-1] / den[-1], rel=1e-9)
    # step response at t_k, from the state recursion
    z = np.zeros(len(C))
    y = []
    for _ in range(200):
        y.append(C @ z)
        z = A @ z + B * 1.0
    _, y_cont = sps.step((num, den), T=np.arange(200) / FS)
    np.testing.assert_allclose(y, y_cont, rtol=0, atol=1e-9)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_zoh_state_space_is_scipy_cont2discrete(order):
    # rths discretises without importing scipy.signal (worker start-up); it must be the same thing
    from scipy import signal as sps

    num, den = PAPER_TABLE4[order]
    A, B, C = zoh_state_space(num, den, 1024.0)
    Ad, Bd, Cd, Dd, _ = sps.cont2discrete(sps.tf2ss(num, den), 1 / 1024.0, method="zoh")
    np.testing.assert_array_equal(A, Ad)
    np.testing.assert_array_equal(B, Bd.ravel())
    np.testing.assert_array_equal(C, Cd.ravel())
    assert float(Dd.ravel()[0]) == 0.0


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")
@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_a_non_monic_denominator_is_the_same_model(order):
    # b0 / (a_n s^n + ...) with a_n != 1: the state space normalises numerator and denominator
    num, den = PAPER_TABLE4[order]
    scaled = zoh_state_space([3.5 * num[0]], [3.5 * c for c in den], 1024.0)
    for a, b in zip(scaled, zoh_state_space(num, den, 1024.0)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)
    from scipy import signal as sps

    _, y = sps.dstep(sps.cont2discrete(([2.0 * num[0]], [2.0 * c for c in den]), 1 / 1024.0, method="zoh"), n=50)
    A, B, C = zoh_state_space([2.0 * num[0]], [2.0 * c for c in den], 1024.0)
    z, ours = np.zeros(len(C)), []
    for _ in range(50):
        ours.append(C @ z)
        z = A @ z + B
    np.testing.assert_allclose(ours, np.ravel(y[0]), rtol=1e-10, atol=1e-14)


def test_the_stored_matrix_exponential_is_scipys_and_a_damaged_store_is_recomputed(tmp_path, monkeypatch):
    """The ZOH exponential is kept on disk so that a new process need not import scipy.linalg;
    what it reads must be scipy's bits, and a damaged file must never be read."""
    import scipy.linalg

    import rths.cache_folder as cache_folder  # where the cache folder is chosen
    from rths.nominal import _stored_expm

    monkeypatch.setattr(cache_folder, "CACHE_DIR", str(tmp_path))
    M = np.array([[-201.6, -9924.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]) / 1024.0
    want = scipy.linalg.expm(M)
    first = _stored_expm(M)
    (stored,) = (tmp_path / "expm").glob("*.bin")
    assert np.array_equal(first, want)
    assert np.array_equal(_stored_expm(M), want)  # read back
    other = _stored_expm(2.0 * M)  # another matrix: another file
    assert np.array_equal(other, scipy.linalg.expm(2.0 * M)) and len(list((tmp_path / "expm").glob("*.bin"))) == 2
    raw = bytearray(stored.read_bytes())
    raw[3] ^= 0x40  # one bit of the matrix
    stored.write_bytes(bytes(raw))
    assert np.array_equal(_stored_expm(M), want)
    stored.write_bytes(b"short")
    assert np.array_equal(_stored_expm(M), want)
    monkeypatch.setattr(cache_folder, "CACHE_DIR", str(tmp_path / "a-file" / "below"))
    (tmp_path / "a-file").write_text("not a folder")
    assert np.array_equal(_stored_expm(M), want)  # nowhere to store: computed
