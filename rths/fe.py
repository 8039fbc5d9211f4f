"""Finite-element matrices of a numerical substructure: read from files (CSV, NPZ, Matrix Market),
massless DOFs condensed statically, natural frequencies, and Rayleigh damping given by its
coefficients or by two frequencies and a ratio.

A frame modelled with rotations and no rotary inertia has a singular (diagonal) mass matrix: the
massless DOFs are condensed out, K_red = K_aa - K_ab K_bb^-1 K_ba (the multi-actuator benchmark's
29-DOF frame: 15 DOFs with mass, 14 rotations without).
"""

from pathlib import Path

import numpy as np

from .errors import InputFileError

MATRIX_SUFFIXES = (".csv", ".npz", ".mtx")


def read_matrix(path: str | Path, name: str | None = None) -> np.ndarray:
    """A square float64 matrix from ``path``: ``.csv`` (numbers separated by commas, one row a line,
    no header), ``.npz`` (the array ``name``, or its only array) or ``.mtx`` (Matrix Market, array
    or coordinate, real or integer, general or symmetric). A file that is not one is an
    :class:`rths.errors.InputFileError` naming it (and the line, for CSV)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in MATRIX_SUFFIXES:
        raise InputFileError(path, f"expected a matrix file ({', '.join(MATRIX_SUFFIXES)}), found {suffix or 'none'}")
    if not path.is_file():
        raise InputFileError(path, "no such file")
    if suffix == ".csv":
        A = _read_csv(path)
    elif suffix == ".npz":
        A = _read_npz(path, name)
    else:
        A = _read_mtx(path)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise InputFileError(path, f"expected a square matrix, found shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise InputFileError(path, "expected finite values, found NaN or inf")
    return A


def _read_csv(path: Path) -> np.ndarray:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(path, f"cannot be read as UTF-8 text ({type(exc).__name__})") from None
    rows = []
    for i, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            rows.append([float(v) for v in line.split(",")])
        except ValueError:
            raise InputFileError(path, f"expected numbers separated by commas, found {line.strip()[:60]!r}",
                                 line=i) from None
        if len(rows[-1]) != len(rows[0]):
            raise InputFileError(path, f"{len(rows[-1])} values, the first row has {len(rows[0])}", line=i)
    if not rows:
        raise InputFileError(path, "no numbers")
    return np.array(rows, dtype=np.float64)


def _read_npz(path: Path, name: str | None) -> np.ndarray:
    try:
        with np.load(path, allow_pickle=False) as data:
            names = list(data.files)
            if name is None:
                if len(names) != 1:
                    raise InputFileError(path, f"holds {len(names)} arrays ({', '.join(names)}); name the one to read")
                name = names[0]
            if name not in names:
                raise InputFileError(path, f"no array {name!r} (has {', '.join(names)})")
            A = data[name]
    except InputFileError:
        raise
    except Exception as exc:  # noqa: BLE001 - numpy's errors for a damaged or foreign file: ours, naming it
        raise InputFileError(path, f"not a readable .npz file ({type(exc).__name__}: {exc})") from None
    if A.dtype.kind not in "fiu":
        raise InputFileError(path, f"array {name!r}: expected numbers, found dtype {A.dtype}")
    return np.asarray(A, dtype=np.float64)


def _read_mtx(path: Path) -> np.ndarray:
    from scipy.io import mmread

    try:
        A = mmread(str(path))
    except Exception as exc:  # noqa: BLE001 - scipy's errors for a malformed file: ours, naming it
        raise InputFileError(path, f"not a readable Matrix Market file ({type(exc).__name__}: {exc})") from None
    A = A.toarray() if hasattr(A, "toarray") else np.asarray(A)
    if A.dtype.kind not in "fiu":
        raise InputFileError(path, f"expected a real matrix, found dtype {A.dtype}")
    return np.asarray(A, dtype=np.float64)


def condense(K: np.ndarray, M: np.ndarray):
    """(K_red, M_red, keep): the DOFs with mass (``keep``, a boolean mask) with the massless ones
    condensed statically. M must be diagonal where it is zero: a massless DOF couples to none."""
    m = np.diag(M)
    keep = m > 0.0
    off = M - np.diag(m)
    if np.any(off[~keep]) or np.any(off[:, ~keep]):
        raise ValueError("M: a DOF without mass has off-diagonal mass; expected a zero row and column")
    Kaa, Kab, Kbb = K[np.ix_(keep, keep)], K[np.ix_(keep, ~keep)], K[np.ix_(~keep, ~keep)]
    if not np.any(~keep):
        return K.copy(), M.copy(), keep
    Kred = Kaa - Kab @ np.linalg.solve(Kbb, Kab.T)
    return Kred, M[np.ix_(keep, keep)], keep


def natural_frequencies_hz(K: np.ndarray, M: np.ndarray) -> np.ndarray:
    """The finite natural frequencies [Hz], ascending (massless DOFs condensed)."""
    from scipy.linalg import eigh

    Kred, Mred, _ = condense(K, M)
    w2 = eigh(Kred, Mred, eigvals_only=True)
    return np.sqrt(np.maximum(w2, 0.0)) / (2.0 * np.pi)


def rayleigh_from_frequencies(w_i: float, w_j: float, zeta: float) -> tuple[float, float]:
    """(a0, a1) of C = a0 M + a1 K with the ratio ``zeta`` at the circular frequencies w_i, w_j [rad/s]."""
    if not 0 < w_i < w_j:
        raise ValueError(f"expected 0 < w_i < w_j, found {w_i:g}, {w_j:g} rad/s")
    return 2.0 * zeta * w_i * w_j / (w_i + w_j), 2.0 * zeta / (w_i + w_j)


def rayleigh_ratios(a0: float, a1: float, w) -> np.ndarray:
    """The damping ratio a0 / (2 w) + a1 w / 2 of C = a0 M + a1 K at the circular frequencies ``w``."""
    w = np.asarray(w, dtype=float)
    return a0 / (2.0 * w) + a1 * w / 2.0


def marths_frame() -> tuple[np.ndarray, np.ndarray]:
    """(K, M) of the maRTHS benchmark's 29-DOF reference frame, SI (``rths/data/marths``)."""
    from importlib import resources

    node = resources.files("rths") / "data" / "marths"
    with resources.as_file(node / "K.csv") as k, resources.as_file(node / "M.csv") as m:
        return read_matrix(k), read_matrix(m)
