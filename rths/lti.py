"""Linear time-invariant plants with several inputs and outputs: a transfer matrix given entry by
entry (zeros, poles, gain) or a state-space model, its realisation and discretisation for a held
command, and its uncertainty model (every root scaled by (1 + sigma n), the static gains held).

The multi-actuator benchmark's transfer system is such a plant (:func:`marths_plant`,
``rths/data/marths/plant_zpk.json``: 2x2, commands and outputs in mm, roots in Hz). The loop of rths runs in metres:
``input_unit`` and ``output_unit`` say what the model's signals are in.

A transfer matrix is realised entry by entry in modal form: for H_ij = k prod(s - z) / prod(s - p)
with distinct poles and fewer zeros than poles, H_ij = sum_l r_l / (s - p_l), each real pole a
state and each complex pair a real 2x2 block. The entries' states are stacked (an n x m matrix of
order-q entries has n m q states), so no polynomial coefficients are ever formed: the frequency
response of the realisation equals the zpk formula to round-off (tests/test_lti.py, 1e-9).
"""

from collections.abc import Sequence
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, field_validator, model_validator

from .model_base import STRICT_MODEL

UNIT_SCALE = {"m": 1.0, "mm": 1e-3}
"""Metres per unit of a model's signal."""

Root = float | tuple[float, float]  # a real root, or [re, im]


class ZpkEntry(BaseModel):
    """H_ij(s) = gain prod(s - zeros) / prod(s - poles), s in rad/s; roots in ``root_unit``."""

    model_config = STRICT_MODEL
    output: int = Field(ge=1, description="i, the output (1-based)")
    input: int = Field(ge=1, description="j, the input (1-based)")
    zeros: list[Root] = Field(default_factory=list, description="zeros: reals, or [re, im] pairs")
    poles: list[Root] = Field(min_length=1, description="poles: reals, or [re, im] pairs (each pair with its "
                                                        "conjugate)")
    gain: float = Field(description="k, for s in rad/s")
    root_unit: Literal["hz", "rad_s"] = Field("rad_s", description="the roots' unit (Hz: times 2 pi)")

    @model_validator(mode="after")
    def _proper(self):
        if len(self.zeros) >= len(self.poles):
            raise ValueError(f"expected fewer zeros than poles (a strictly proper entry: the plant's output at t_k "
                             f"cannot depend on the command of t_k), found {len(self.zeros)} zeros and "
                             f"{len(self.poles)} poles")
        for name in ("zeros", "poles"):
            roots = _complex(getattr(self, name), 1.0)
            for r in roots[roots.imag != 0]:
                if not np.any(np.isclose(roots, np.conj(r), rtol=0, atol=1e-12 * max(1.0, abs(r)))):
                    raise ValueError(f"{name}: {r} has no conjugate; expected complex roots in conjugate pairs")
        if np.any(_complex(self.poles, 1.0).real >= 0):
            raise ValueError("poles: expected every pole in the left half plane (a stable plant)")
        return self

    def roots(self) -> tuple[np.ndarray, np.ndarray]:
        """(zeros, poles) as complex arrays in rad/s."""
        scale = 2.0 * np.pi if self.root_unit == "hz" else 1.0
        return _complex(self.zeros, scale), _complex(self.poles, scale)


def _complex(roots: Sequence[Root], scale: float) -> np.ndarray:
    return np.array([complex(r[0], r[1]) if isinstance(r, (tuple, list)) else complex(r, 0.0) for r in roots],
                    dtype=complex) * scale


def zpk_response(zeros: np.ndarray, poles: np.ndarray, gain: float, s: np.ndarray) -> np.ndarray:
    """gain prod(s - z) / prod(s - p) at the complex frequencies ``s``."""
    s = np.asarray(s, dtype=complex)
    num = np.prod(s[..., None] - zeros, axis=-1) if len(zeros) else np.ones_like(s)
    return gain * num / np.prod(s[..., None] - poles, axis=-1)


def dc_gain(zeros: np.ndarray, poles: np.ndarray, gain: float) -> float:
    """H(0), real for roots in conjugate pairs."""
    return float(zpk_response(zeros, poles, gain, np.zeros(1))[0].real)


def modal_realisation(zeros: np.ndarray, poles: np.ndarray, gain: float):
    """(A, B, C) of one strictly proper entry with distinct poles, in real modal form."""
    residues = []
    for i, p in enumerate(poles):
        others = np.delete(poles, i)
        if np.any(np.isclose(others, p, rtol=1e-12, atol=0)):
            raise ValueError(f"repeated pole {p}: a transfer-matrix entry needs distinct poles (give the plant as a "
                             f"state-space model instead)")
        num = np.prod(p - zeros) if len(zeros) else 1.0
        residues.append(gain * num / np.prod(p - others))
    blocks_a, blocks_b, blocks_c = [], [], []
    done = np.zeros(len(poles), dtype=bool)
    for i, (p, r) in enumerate(zip(poles, residues)):
        if done[i]:
            continue
        done[i] = True
        if p.imag == 0:
            blocks_a.append(np.array([[p.real]]))
            blocks_b.append(np.array([1.0]))
            blocks_c.append(np.array([r.real]))
            continue
        j = next(j for j in range(len(poles)) if not done[j] and np.isclose(poles[j], np.conj(p), rtol=1e-12, atol=0))
        done[j] = True
        # r/(s - p) + conj(r)/(s - conj(p)) = (2 Re r (s - a) - 2 Im r b) / ((s - a)^2 + b^2): x' = [[a, b],
        # [-b, a]] x + [0, 1] u, y = [-2 Im r, 2 Re r] x
        a, b = p.real, abs(p.imag)
        rr = r if p.imag > 0 else np.conj(r)  # the residue of the pole with b > 0
        blocks_a.append(np.array([[a, b], [-b, a]]))
        blocks_b.append(np.array([0.0, 1.0]))
        blocks_c.append(np.array([-2.0 * rr.imag, 2.0 * rr.real]))
    n = sum(len(b) for b in blocks_b)
    A, B, C = np.zeros((n, n)), np.zeros(n), np.zeros(n)
    at = 0
    for a_, b_, c_ in zip(blocks_a, blocks_b, blocks_c):
        m = len(b_)
        A[at:at + m, at:at + m], B[at:at + m], C[at:at + m] = a_, b_, c_
        at += m
    return A, B, C


class TransferMatrix(BaseModel):
    """An n x m transfer matrix given entry by entry (absent entries are zero)."""

    model_config = STRICT_MODEL
    type: Literal["transfer_matrix"]
    outputs: int = Field(ge=1)
    inputs: int = Field(ge=1)
    entries: dict[str, ZpkEntry] = Field(min_length=1, description="NAME -> entry (e.g. H11)")

    @model_validator(mode="after")
    def _places(self):
        seen = {}
        for name, e in self.entries.items():
            if e.output > self.outputs or e.input > self.inputs:
                raise ValueError(f"entries.{name}: output {e.output}, input {e.input} outside the {self.outputs} x "
                                 f"{self.inputs} matrix")
            if (e.output, e.input) in seen:
                raise ValueError(f"entries.{name}: the same place as {seen[(e.output, e.input)]}")
            seen[(e.output, e.input)] = name
        return self

    def state_space(self):
        """(A, B, C, D) of the matrix: the entries' modal realisations stacked (D = 0)."""
        parts = []
        for e in self.entries.values():
            z, p = e.roots()
            parts.append((e, *modal_realisation(z, p, e.gain)))
        n = sum(len(b) for _, _, b, _ in parts)
        A, B, C = np.zeros((n, n)), np.zeros((n, self.inputs)), np.zeros((self.outputs, n))
        at = 0
        for e, a_, b_, c_ in parts:
            m = len(b_)
            A[at:at + m, at:at + m] = a_
            B[at:at + m, e.input - 1] = b_
            C[e.output - 1, at:at + m] = c_
            at += m
        return A, B, C, np.zeros((self.outputs, self.inputs))

    def response(self, s) -> np.ndarray:
        """H(s), (len(s), outputs, inputs), from the zpk entries."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        H = np.zeros((len(s), self.outputs, self.inputs), dtype=complex)
        for e in self.entries.values():
            z, p = e.roots()
            H[:, e.output - 1, e.input - 1] = zpk_response(z, p, e.gain, s)
        return H

    def dc_gains(self) -> np.ndarray:
        """H(0), (outputs, inputs)."""
        return self.response(np.zeros(1))[0].real


class StateSpace(BaseModel):
    """x' = A x + B u, y = C x (continuous, strictly proper: D = 0)."""

    model_config = STRICT_MODEL
    type: Literal["state_space"]
    A: list[list[float]]
    B: list[list[float]]
    C: list[list[float]]
    D: list[list[float]] | None = Field(None, description="zeros (a plant without feedthrough); null: zeros")

    @model_validator(mode="after")
    def _shapes(self):
        A, B, C = (np.asarray(m, dtype=float) for m in (self.A, self.B, self.C))
        n = len(A)
        if A.shape != (n, n) or n == 0:
            raise ValueError(f"A: expected a square matrix, found {A.shape}")
        if B.ndim != 2 or B.shape[0] != n:
            raise ValueError(f"B: expected {n} rows (A is {n} x {n}), found {B.shape}")
        if C.ndim != 2 or C.shape[1] != n:
            raise ValueError(f"C: expected {n} columns (A is {n} x {n}), found {C.shape}")
        if self.D is not None and np.any(np.asarray(self.D, dtype=float) != 0):
            raise ValueError("D: expected zeros (the plant's output at t_k cannot depend on the command of t_k)")
        if np.any(np.linalg.eigvals(A).real >= 0):
            raise ValueError("A: expected every eigenvalue in the left half plane (a stable plant)")
        return self

    @property
    def outputs(self) -> int:
        return len(self.C)

    @property
    def inputs(self) -> int:
        return len(self.B[0])

    def state_space(self):
        A, B, C = (np.asarray(m, dtype=float) for m in (self.A, self.B, self.C))
        return A, B, C, np.zeros((len(C), B.shape[1]))

    def response(self, s) -> np.ndarray:
        A, B, C, _ = self.state_space()
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        eye = np.eye(len(A))
        return np.array([C @ np.linalg.solve(si * eye - A, B) for si in s])

    def dc_gains(self) -> np.ndarray:
        return self.response(np.zeros(1))[0].real


class LtiPlantParams(BaseModel):
    """A linear plant of as many outputs as inputs (the loop's channels: one per actuator)."""

    model_config = STRICT_MODEL
    model: TransferMatrix | StateSpace = Field(discriminator="type")
    input_unit: Literal["m", "mm"] = Field("m", description="the model's command unit")
    output_unit: Literal["m", "mm"] = Field("m", description="the model's output unit")
    discretisation: Literal["zoh", "rk4"] = Field(
        "zoh", description="zoh: exact for a command held over the tick; rk4: one classical Runge-Kutta step of the "
                           "tick with the command held (the benchmark's Simulink ode4 at the loop rate)")

    @field_validator("model")
    @classmethod
    def _square(cls, v):
        if v.outputs != v.inputs:
            raise ValueError(f"expected as many outputs as inputs (one per actuator), found {v.outputs} x {v.inputs}")
        return v


def discretise(A: np.ndarray, B: np.ndarray, dt: float, method: str) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) with x_k+1 = Phi x_k + Gamma u_k for u held over the tick: ``zoh`` exactly
    (the exponential of [[A, B], [0, 0]] dt), ``rk4`` as one classical Runge-Kutta step of dt
    (linear, so the step is a matrix: Phi = sum_(i<=4) (A dt)^i / i!, Gamma = sum_(i<=4)
    A^(i-1) dt^i / i! B)."""
    n, m = B.shape
    if method == "zoh":
        from .nominal import _stored_expm

        M = np.zeros((n + m, n + m))
        M[:n, :n], M[:n, n:] = A * dt, B * dt
        E = _stored_expm(M)
        return np.ascontiguousarray(E[:n, :n]), np.ascontiguousarray(E[:n, n:])
    if method != "rk4":
        raise ValueError(f"discretisation: expected zoh or rk4, found {method!r}")
    Ah = A * dt
    Phi, term = np.eye(n), np.eye(n)
    Gam, gterm = np.zeros((n, m)), B * dt
    for i in range(1, 5):
        term = term @ Ah / i
        Phi = Phi + term
        Gam = Gam + gterm
        gterm = Ah @ gterm / (i + 1)
    return Phi, Gam


# ---- uncertainty: every root scaled by (1 + sigma n), shared roots drawn once, gains rescaled ----

class RootGroup(BaseModel):
    """The roots of one sigma: a root listed here is scaled by (1 + sigma n) with its own n, in every
    entry that has it (a root shared by entries is drawn once); a complex root as a whole (its
    conjugate follows)."""

    model_config = STRICT_MODEL
    roots: list[Root] = Field(min_length=1, description="nominal roots, in the entries' root_unit")
    sigma: float = Field(ge=0)


def draw_transfer_matrix(tm: TransferMatrix, groups: Sequence[RootGroup], rng: np.random.Generator) -> tuple[
        TransferMatrix, list[complex]]:
    """A drawn plant: each root of ``groups``, in their order (and each complex one once, its
    conjugate following), scaled by (1 + sigma n), n ~ N(0, 1) from ``rng``; in every entry that has
    it; each entry's gain rescaled so that its static gain is the nominal one exactly. Returns the
    plant and the drawn roots, in the draw's order (for the run's row)."""
    drawn: list[tuple[complex, complex]] = []  # (nominal, drawn), in the entries' root unit
    for g in groups:
        for root in _complex(g.roots, 1.0):
            if root.imag < 0 and any(np.isclose(root, np.conj(n0), rtol=1e-12, atol=0) for n0, _ in drawn):
                continue  # the conjugate of a root drawn already
            drawn.append((root, root * (1.0 + g.sigma * rng.standard_normal())))

    def moved(r: complex) -> complex:
        for n0, d in drawn:
            if np.isclose(r, n0, rtol=1e-12, atol=0):
                return d
            if r.imag != 0 and np.isclose(r, np.conj(n0), rtol=1e-12, atol=0):
                return np.conj(d)
        return r

    entries = {}
    for name, e in tm.entries.items():
        z, p = _complex(e.zeros, 1.0), _complex(e.poles, 1.0)
        z2, p2 = np.array([moved(r) for r in z], dtype=complex), np.array([moved(r) for r in p], dtype=complex)
        scale = 2.0 * np.pi if e.root_unit == "hz" else 1.0
        nominal = dc_gain(z * scale, p * scale, e.gain)
        unit = dc_gain(z2 * scale, p2 * scale, 1.0)
        entries[name] = e.model_copy(update={
            "zeros": [_as_root(r) for r in z2], "poles": [_as_root(r) for r in p2], "gain": nominal / unit})
    return tm.model_copy(update={"entries": entries}), [d for _, d in drawn]


def _as_root(r: complex) -> Root:
    return float(r.real) if r.imag == 0 else (float(r.real), float(r.imag))


# ---- the multi-actuator benchmark's transfer system (rths/data/marths/plant_zpk.json) ----

MARTHS_PLANT_FILE = ("data", "marths", "plant_zpk.json")


def _marths_json() -> dict:
    import json
    from importlib import resources

    node = resources.files("rths")
    for part in MARTHS_PLANT_FILE:
        node = node / part
    return json.loads(node.read_text(encoding="utf-8"))


def marths_plant() -> TransferMatrix:
    """The maRTHS benchmark's 2x2 transfer system, roots in Hz, commands and outputs in mm
    (``rths/data/marths/README.md``)."""
    data = _marths_json()
    entries = {name: ZpkEntry(output=e["output"], input=e["input"], zeros=e["zeros_hz"],
                              poles=[(p[0], p[1]) if p[1] else p[0] for p in e["poles_hz"]], gain=e["gain"],
                              root_unit="hz")
               for name, e in data["entries"].items()}
    return TransferMatrix(type="transfer_matrix", outputs=2, inputs=2, entries=entries)


def marths_uncertainty() -> list[RootGroup]:
    """The benchmark's uncertainty model (fcn_build_uncert_plant.m) as root groups, in the
    repository's draw order: the H11/H21 zeros (sigma 0.055), their real poles (0.06), the frame
    pole pair (0.05), the H12 zero, the H12/H22 real poles and the H22 zero (0.03 each)."""
    sigma = _marths_json()["uncertainty"]["sigma"]
    by = {k.split(" ")[0]: v for k, v in sigma.items()}
    return [RootGroup(roots=[-120.0, -90.0], sigma=by["H11_H21_zeros"]),
            RootGroup(roots=[-2.65, -40.0], sigma=by["H11_H21_real_poles"]),
            RootGroup(roots=[(-50.0, 63.0)], sigma=by["frame_pole_pair"]),
            RootGroup(roots=[-3.0], sigma=by["H12_zero"]),
            RootGroup(roots=[-3.5, -18.5], sigma=by["H12_H22_real_poles"]),
            RootGroup(roots=[-5.0], sigma=by["H22_zero"])]
