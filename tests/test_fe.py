"""Finite-element matrices (rths.fe): the maRTHS frame's frequencies and Rayleigh damping, static
condensation against a hand case, and the matrix readers (every input a matrix or our error)."""

import math

import numpy as np
import pytest
from helpers import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from rths.errors import InputFileError
from rths.fe import (
    condense,
    marths_frame,
    natural_frequencies_hz,
    rayleigh_from_frequencies,
    rayleigh_ratios,
    read_matrix,
)

STATED_HZ = [2.2913, 12.7480, 26.2803, 26.5352, 29.9124]  # the facts file's first five modes


def test_the_benchmark_frames_frequencies_and_damping():
    K, M = marths_frame()
    assert K.shape == M.shape == (29, 29) and np.array_equal(K, K.T) and np.count_nonzero(np.diag(M)) == 15
    f = natural_frequencies_hz(K, M)
    assert len(f) == 15  # the 14 rotations without mass condensed out
    np.testing.assert_allclose(f[:5], STATED_HZ, atol=5e-5)  # as stated, 4 decimals
    a0, a1 = rayleigh_from_frequencies(13.493, 165.125, 0.05)
    assert a0 == pytest.approx(1.2473724, rel=1e-7) and a1 == pytest.approx(5.5985399e-4, rel=1e-7)
    ratios = 100 * rayleigh_ratios(a0, a1, 2 * np.pi * f[:5])
    np.testing.assert_allclose(ratios, [4.74, 3.02, 5.00, 5.04, 5.59], atol=5e-3)  # as stated, 2 decimals
    assert rayleigh_ratios(a0, a1, [13.493, 165.125]) == pytest.approx([0.05, 0.05], rel=1e-12)


def test_condensation_by_hand():
    """Two springs in series with the middle node massless: k_eq = k1 k2 / (k1 + k2)."""
    k1, k2, m = 3.0e6, 1.0e6, 250.0
    # DOFs: the massless middle node, the mass; the base fixed
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    M = np.diag([0.0, m])
    Kred, Mred, keep = condense(K, M)
    assert keep.tolist() == [False, True] and Mred.tolist() == [[m]]
    assert Kred[0, 0] == pytest.approx(k1 * k2 / (k1 + k2), rel=1e-14)
    assert natural_frequencies_hz(K, M)[0] == pytest.approx(math.sqrt(k1 * k2 / (k1 + k2) / m) / (2 * math.pi),
                                                            rel=1e-12)
    with pytest.raises(ValueError, match="off-diagonal mass"):
        condense(K, np.array([[0.0, 1.0], [1.0, m]]))


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".mtx"])
def test_a_matrix_reads_back_from_each_format(tmp_path, suffix):
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6)) * 10.0 ** rng.integers(-8, 9, size=(6, 6))
    A = A + A.T
    path = tmp_path / f"k{suffix}"
    if suffix == ".csv":
        path.write_text("\n".join(",".join(repr(float(v)) for v in row) for row in A) + "\n")
    elif suffix == ".npz":
        np.savez(path, K=A)
    else:
        from scipy.io import mmwrite

        mmwrite(str(path), A, precision=17)
    B = read_matrix(path)
    np.testing.assert_array_equal(B, A) if suffix != ".mtx" else np.testing.assert_allclose(B, A, rtol=1e-15)


def test_bad_files_name_the_file_and_what_was_expected(tmp_path):
    cases = {"a.csv": ("1,2\n3,x\n", r"a.csv:2: expected numbers"), "b.csv": ("1,2\n3\n", r"b.csv:2: 1 values"),
             "c.csv": ("1,2,3\n4,5,6\n", r"square matrix, found shape \(2, 3\)"), "d.csv": ("\n\n", "no numbers"),
             "e.csv": ("1,nan\n2,3\n", "finite"), "f.txt": ("1", "expected a matrix file"),
             "g.npz": ("not a zip", "not a readable .npz"), "h.mtx": ("%%MatrixMarket junk\n", "Matrix Market")}
    for name, (text, pattern) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(InputFileError, match=pattern):
            read_matrix(tmp_path / name)
    np.savez(tmp_path / "two.npz", K=np.eye(2), M=np.eye(2))
    with pytest.raises(InputFileError, match="holds 2 arrays"):
        read_matrix(tmp_path / "two.npz")
    assert read_matrix(tmp_path / "two.npz", "M").tolist() == [[1.0, 0.0], [0.0, 1.0]]
    with pytest.raises(InputFileError, match="no such file"):
        read_matrix(tmp_path / "none.csv")


@fuzz_settings(300)
@given(st.binary(max_size=300), st.sampled_from([".csv", ".npz", ".mtx"]))
def test_any_file_is_a_matrix_or_our_error(tmp_path_factory, data, suffix):
    path = tmp_path_factory.mktemp("fuzz") / f"m{suffix}"
    path.write_bytes(data)
    try:
        A = read_matrix(path)
    except InputFileError as exc:
        assert str(path) in str(exc)
    else:
        assert A.ndim == 2 and A.shape[0] == A.shape[1] and np.all(np.isfinite(A))
