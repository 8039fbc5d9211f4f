"""Nominal models G0 and what the controllers derive from them (model-spec 3.1-3.2).

An all-pole nominal model is ``G0 = b0 / (s^n + a_{n-1} s^{n-1} + ... + a_0)``. Its inverse
is ``u = sum_j c_j t^(j)`` with ``c_j = a_j / b0`` (a_n = 1), applied in discrete time with
causal backward differences of spacing ``L`` ticks.
"""

from functools import lru_cache
from math import comb
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, Discriminator, Field, Tag, field_validator, model_validator

from .model_base import STRICT_MODEL

# Paper Table 4, "Nominal model" column: (numerator, denominator), highest power first.
PAPER_TABLE4 = {
    1: ([48.66], [1.0, 45.36]),
    2: ([9921.0], [1.0, 201.6, 9924.0]),
    3: ([7.584e6], [1.0, 763.7, 1.561e5, 7.586e6]),
    4: ([1.993e10], [1.0, 2628.0, 2.009e6, 4.1e8, 1.993e10]),
}


class _Frozen(BaseModel):
    model_config = STRICT_MODEL


class Table4Nominal(_Frozen):
    """``nominal: {paper_table4: N}``: the paper's Table 4 G0 of order N (1-4)."""

    paper_table4: Literal[1, 2, 3, 4]

    def transfer_function(self):
        num, den = PAPER_TABLE4[self.paper_table4]
        return list(num), list(den)


class ExplicitNominal(_Frozen):
    """``nominal: {numerator: [b0], denominator: [1, a_{n-1}, ..., a_0]}`` (highest power first)."""

    numerator: list[float] = Field(min_length=1, max_length=1)
    denominator: list[float] = Field(min_length=2, max_length=5)
    source: str = Field("", description="provenance, e.g. the identification result it came from")

    @field_validator("denominator")
    @classmethod
    def _nonzero_leading(cls, den):
        if den[0] == 0:
            raise ValueError("expected a non-zero leading coefficient, found 0")
        return den

    @model_validator(mode="after")
    def _nonzero_gain(self):
        if self.numerator[0] == 0:
            raise ValueError("numerator: expected a non-zero gain b0, found 0")
        return self

    def transfer_function(self):
        lead = self.denominator[0]
        return [self.numerator[0] / lead], [c / lead for c in self.denominator]


def _nominal_kind(value):
    # pick the member by its key, so that an error names one form, not every alternative
    if isinstance(value, dict):
        if "paper_table4" in value:
            return "table4"
        if "numerator" in value or "denominator" in value:
            return "explicit"
        return None
    return "table4" if isinstance(value, Table4Nominal) else "explicit"


NominalSpec = Annotated[
    Annotated[Table4Nominal, Tag("table4")] | Annotated[ExplicitNominal, Tag("explicit")],
    Discriminator(
        _nominal_kind,
        custom_error_type="nominal_form",
        custom_error_message="expected {paper_table4: 1-4} or {numerator: [b0], denominator: [1, ...]}",
    ),
]


def inverse_coefficients(num, den):
    """``c_j = a_j / b0`` for j = 0..n (lowest derivative first), ``a_n = 1``."""
    den = np.asarray(den, dtype=float)
    b0 = float(num[-1]) / den[0]
    return (den / den[0])[::-1] / b0


def im_weights(c, fs, L):
    """Backward-difference weights: ``w_i = sum_{j>=i} c_j (-1)^i binom(j, i) / Delta^j``.

    Parameters
    ----------
    c : (n+1,) inverse coefficients, lowest derivative first.
    fs : controller rate [Hz].
    L : tap spacing [ticks]; Delta = L / fs.
    """
    return np.array(_im_weights_cached(tuple(map(float, c)), float(fs), L))


@lru_cache(maxsize=256)  # every run of a sweep asks for the same few (10 us each)
def _im_weights_cached(c, fs, L):
    n = len(c) - 1
    delta = L / fs
    w = np.zeros(n + 1)
    for i in range(n + 1):
        w[i] = sum(c[j] * (-1) ** i * comb(j, i) / delta**j for j in range(i, n + 1))
    return tuple(w)


def zoh_state_space(num, den, fs):
    """ZOH discretisation of G0 at ``fs``: (A_n, B_n, C_n) with ``d0_k = C_n z_k`` (spec 3.2).

    Returns fresh copies; the discretisation itself is cached (a sweep discretises the same
    model for every run, and the matrix exponential costs more than a short run's kernel).
    """
    return tuple(a.copy() for a in _zoh_cached(tuple(map(float, num)), tuple(map(float, den)), float(fs)))


def allpole_state_space(num, den):
    """Controllable canonical form of b0 / (a_n s^n + ... + a0) (as scipy's tf2ss); a non-monic
    denominator is normalised (numerator and denominator divided by a_n)."""
    lead = float(den[0])
    if lead == 0:
        raise ValueError("denominator: expected a non-zero leading coefficient, found 0")
    den = np.asarray(den, dtype=np.float64) / lead
    n = len(den) - 1
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, n))
    C[0, -1] = float(num[-1]) / lead
    return A, B, C


@lru_cache(maxsize=256)
def _zoh_cached(num, den, fs):
    # ZOH: the exponential of [[A, B], [0, 0]] dt holds Ad and Bd (scipy's cont2discrete, without
    # importing scipy.signal into every worker process)
    if len(num) != 1:
        raise ValueError("nominal model must be all-pole with a constant numerator")
    A, B, Cd = allpole_state_space(num, den)
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n:] = B
    E = _stored_expm((1.0 / fs) * M)
    Ad, Bd = E[:n, :n], E[:n, n:]
    return (
        np.ascontiguousarray(Ad, dtype=np.float64),
        np.ascontiguousarray(np.ravel(Bd), dtype=np.float64),
        np.ascontiguousarray(np.ravel(Cd), dtype=np.float64),
    )


def _stored_expm(M):
    """``scipy.linalg.expm(M)``, kept on disk beside the compiled kernels: a new process that
    discretises a model again reads the bits scipy gave, instead of importing scipy.linalg
    (0.12 s, more than a short run). The key holds M's bytes, this file and the numpy and scipy
    versions; a missing, damaged or unwritable store just computes."""
    import hashlib
    import os
    from importlib.metadata import version
    from pathlib import Path

    from .cache_folder import CACHE_DIR

    M = np.ascontiguousarray(M, dtype=np.float64)
    key = hashlib.sha256(b"".join([
        repr(M.shape).encode(), M.tobytes(), Path(__file__).read_bytes(),
        version("numpy").encode(), version("scipy").encode()])).hexdigest()[:32]
    path = Path(CACHE_DIR) / "expm" / f"{key}.bin"
    try:  # the matrix's bytes, then their sha256 (a damaged file is recomputed, never read)
        raw = path.read_bytes()
        body, check = raw[:-32], raw[-32:]
        if len(body) == M.nbytes and hashlib.sha256(body).digest() == check:
            return np.frombuffer(body, dtype=np.float64).reshape(M.shape).copy()
    except OSError:
        pass
    from scipy.linalg import expm  # here: config validation needs no scipy

    E = np.ascontiguousarray(expm(M), dtype=np.float64)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(E.tobytes() + hashlib.sha256(E.tobytes()).digest())
        os.replace(tmp, path)  # atomic: processes that store the same key write the same bytes
    except OSError:
        pass
    return E
