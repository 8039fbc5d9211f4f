"""Linear shear-frame structures for virtual RTHS (model-spec 4.3, paper Secs. 3.1 and 4.1).

The numerical substructure is ``M x'' + C x' + K x = -M iota a_g - e_1 f``: floor displacements x
relative to the ground [m], ground acceleration a_g [m/s^2], and the damper force f [N] acting
between the ground and floor 1. :func:`shear_frame` assembles M, K from floor masses and story
stiffnesses and fits Rayleigh damping C = alpha M + beta K to two modes; :func:`explicit_frame`
takes the matrices as given. A study describes a structure with :class:`StructureSpec`.
"""

import dataclasses
import functools
import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, Field, field_validator, model_validator

from .errors import ConfigError
from .model_base import STRICT_MODEL

PRESETS = ("paper_3story", "paper_4story")


@dataclasses.dataclass(frozen=True, eq=False)
class ShearFrame:
    """A linear structure ``M x'' + C x' + K x = -M iota a_g - e_1 f``.

    Parameters
    ----------
    M, C, K : ndarray, shape (n, n)
        Mass [kg], damping [N s/m] and stiffness [N/m] matrices (read-only float64 copies).
    name : str
        Label.
    rayleigh : (alpha, beta) or None
        The Rayleigh coefficients C = alpha M + beta K [1/s, s] when C was fitted that way.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    name: str = "frame"
    rayleigh: tuple | None = None

    def __post_init__(self):
        for key in ("M", "C", "K"):
            a = np.array(getattr(self, key), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, key, a)

    @property
    def n(self) -> int:
        """Number of stories (degrees of freedom)."""
        return self.M.shape[0]

    @property
    def influence(self) -> np.ndarray:
        """Ground-motion influence vector iota (ones: every floor moves with the ground)."""
        return np.ones(self.n)

    def modes(self):
        """Undamped modes: (omega [rad/s], Phi), ascending, Phi mass-normalised (Phi^T M Phi = I)."""
        import scipy.linalg

        lam, phi = scipy.linalg.eigh(self.K, self.M)
        return np.sqrt(lam), phi

    def natural_frequencies_hz(self) -> np.ndarray:
        """Undamped natural frequencies f_i = omega_i / (2 pi) [Hz], ascending."""
        return self.modes()[0] / (2 * np.pi)

    def damping_ratios(self) -> np.ndarray:
        """Modal damping ratios zeta_i = phi_i^T C phi_i / (2 omega_i) (mass-normalised modes).

        Exact for classical (e.g. Rayleigh) damping; for a non-proportional C it is the diagonal
        approximation.
        """
        omega, phi = self.modes()
        return np.diag(phi.T @ self.C @ phi) / (2 * omega)


def rayleigh_coefficients(omega_i: float, omega_j: float, zeta_i: float, zeta_j: float):
    """(alpha, beta) with zeta(omega) = alpha / (2 omega) + beta omega / 2 through two modes.

    Parameters
    ----------
    omega_i, omega_j : float
        The two modes' circular frequencies [rad/s] (distinct).
    zeta_i, zeta_j : float
        Their damping ratios [-].
    """
    a = np.array([[1 / (2 * omega_i), omega_i / 2], [1 / (2 * omega_j), omega_j / 2]])
    alpha, beta = np.linalg.solve(a, [zeta_i, zeta_j])
    return float(alpha), float(beta)


def shear_stiffness(stiffnesses) -> np.ndarray:
    """Tridiagonal story-stiffness matrix: K_ii = k_i + k_{i+1}, K_nn = k_n, K_i,i+1 = -k_{i+1}."""
    k = np.asarray(stiffnesses, dtype=np.float64)
    n = len(k)
    K = np.diag(k + np.append(k[1:], 0.0))
    off = -k[1:]
    K[np.arange(n - 1), np.arange(1, n)] = off
    K[np.arange(1, n), np.arange(n - 1)] = off
    return K


def _vector_issues(field, values):
    issues = []
    for i, v in enumerate(values):
        if not (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)):
            issues.append((f"{field}[{i}]", f"expected a positive number, found {v!r}"))
        elif not (math.isfinite(v) and v > 0):
            issues.append((f"{field}[{i}]", f"expected a positive finite number, found {v!r}"))
    return issues


def _damping_issues(n, damping_ratios, damping_modes):
    issues = []
    if len(damping_ratios) != 2:
        issues.append(("damping_ratios", f"expected 2 ratios (one per fitted mode), found {len(damping_ratios)}"))
    else:
        for i, z in enumerate(damping_ratios):
            if not (isinstance(z, (int, float, np.integer, np.floating)) and math.isfinite(z) and 0 <= z < 1):
                issues.append((f"damping_ratios[{i}]", f"expected a ratio in [0, 1), found {z!r}"))
    if len(damping_modes) != 2:
        issues.append(("damping_modes", f"expected 2 mode numbers, found {len(damping_modes)}"))
        return issues
    mode_issues = []
    for i, m in enumerate(damping_modes):
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
            mode_issues.append((f"damping_modes[{i}]", f"expected a mode number >= 1, found {m!r}"))
        elif m > n:
            mode_issues.append((f"damping_modes[{i}]", f"mode {m} is beyond the frame's {n} modes"))
    if not mode_issues and damping_modes[0] == damping_modes[1]:
        mode_issues.append(("damping_modes", f"expected two different modes, found {list(damping_modes)}"))
    return issues + mode_issues


def shear_frame(masses, stiffnesses, damping_ratios=(0.02, 0.02), damping_modes=(1, 2), name="shear_frame"):
    """A shear frame from floor masses and story stiffnesses, with Rayleigh damping.

    Parameters
    ----------
    masses : sequence of float, length n
        Lumped floor masses m_1 (floor 1, above the ground) .. m_n [kg].
    stiffnesses : sequence of float, length n
        Story stiffnesses k_1 (ground to floor 1) .. k_n [N/m].
    damping_ratios : (zeta_a, zeta_b)
        Damping ratios of the two fitted modes [-].
    damping_modes : (a, b)
        The fitted modes, numbered from 1 (ascending frequency).
    name : str

    Returns
    -------
    ShearFrame
        M = diag(m), K = :func:`shear_stiffness`, C = alpha M + beta K with ``rayleigh`` set.

    Raises
    ------
    ConfigError
        Every problem at once, each naming its argument (lengths differ, a non-positive value,
        a mode beyond the frame size, ...).
    """
    masses, stiffnesses = list(masses), list(stiffnesses)
    issues = _vector_issues("masses", masses) + _vector_issues("stiffnesses", stiffnesses)
    if not masses:
        issues.append(("masses", "expected at least one floor mass, found none"))
    if len(masses) != len(stiffnesses):
        issues.append(("stiffnesses", f"expected one stiffness per story ({len(masses)} masses), "
                                      f"found {len(stiffnesses)}"))
    issues += _damping_issues(len(masses), list(damping_ratios), list(damping_modes))
    if issues:
        raise ConfigError(issues)
    M = np.diag(np.asarray(masses, dtype=np.float64))
    K = shear_stiffness(stiffnesses)
    import scipy.linalg

    omega = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True))
    i, j = (int(m) - 1 for m in damping_modes)
    alpha, beta = rayleigh_coefficients(omega[i], omega[j], float(damping_ratios[0]), float(damping_ratios[1]))
    return ShearFrame(M, alpha * M + beta * K, K, name, (alpha, beta))


def _matrix_issues(key, A, n=None, definite=True):
    """Problems of one matrix: 2-D, square, n x n, finite, symmetric, positive (semi-)definite."""
    A = np.asarray(A, dtype=np.float64) if not isinstance(A, np.ndarray) else A
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        return [(key, f"expected a non-empty square matrix, found shape {A.shape}")]
    if n is not None and A.shape[0] != n:
        return [(key, f"expected {n} x {n} (the size of M), found {A.shape[0]} x {A.shape[1]}")]
    if not np.all(np.isfinite(A)):
        return [(key, "expected finite numbers, found NaN or inf")]
    scale = float(np.max(np.abs(A))) or 1.0
    asym = float(np.max(np.abs(A - A.T)))
    if asym > 1e-10 * scale:
        return [(key, f"expected a symmetric matrix, found max abs({key} - {key}^T) = {asym:.3g}")]
    lam_min = float(np.linalg.eigvalsh(0.5 * (A + A.T))[0])
    if definite and lam_min <= 1e-12 * scale:
        return [(key, f"expected a positive definite matrix, found smallest eigenvalue {lam_min:.6g}")]
    if not definite and lam_min < -1e-10 * scale:
        return [(key, f"expected a positive semi-definite matrix, found smallest eigenvalue {lam_min:.6g}")]
    return []


def explicit_frame(M, C, K, name="explicit_frame"):
    """A structure from given M, C, K [kg, N s/m, N/m].

    Checks: square, all three the same size, finite, symmetric, M and K positive definite, C
    positive semi-definite (C = 0 is an undamped frame).

    Raises
    ------
    ConfigError
        Every problem at once, each naming ``M``, ``C`` or ``K``.
    """
    mats = {}
    issues = []
    for key, A in (("M", M), ("C", C), ("K", K)):
        try:
            mats[key] = np.array(A, dtype=np.float64)
        except (TypeError, ValueError):
            issues.append((key, "expected a matrix of numbers (a list of equal-length rows)"))
    if "M" in mats:
        issues += _matrix_issues("M", mats["M"])
        n = mats["M"].shape[0] if mats["M"].ndim == 2 else None
    else:
        n = None
    for key in ("C", "K"):
        if key in mats:
            issues += _matrix_issues(key, mats[key], n, definite=(key == "K"))
    if issues:
        raise ConfigError(issues)
    return ShearFrame(mats["M"], mats["C"], mats["K"], name)


def paper_3story() -> ShearFrame:
    """The seed paper's Sec. 3.1 frame (model-spec 4.3): m = 2.05e4 kg, k = 3.773e7 N/m per
    story, 2 % Rayleigh damping on modes 1-2 (3.039 / 8.514 / 12.303 Hz; alpha = 0.56283 1/s,
    beta = 5.5105e-4 s; mode 3 gets 2.49 %)."""
    return shear_frame([2.05e4] * 3, [3.773e7] * 3, (0.02, 0.02), (1, 2), name="paper_3story")


def paper_4story() -> ShearFrame:
    """The seed paper's Sec. 4.1 frame (the experiments): m = 20e3 kg, k = 5.9448e7 N/m per
    story, 2 % Rayleigh damping on modes 1-2 (3.014 / 8.677 / 13.294 / 16.308 Hz)."""
    return shear_frame([20e3] * 4, [5.9448e7] * 4, (0.02, 0.02), (1, 2), name="paper_4story")


_PRESET_FUNCS = {"paper_3story": paper_3story, "paper_4story": paper_4story}


BENCHMARK_CASES = (1, 2, 3, 4)
"""The building cases of the RTHS benchmark (Silva et al. 2020), bundled as package data."""
BENCHMARK_CASES_FILE = ("data", "benchmark", "building_cases.json")


@functools.lru_cache(maxsize=1)
def _benchmark_cases() -> dict:
    import json
    from importlib import resources

    node = resources.files("rths")
    for part in BENCHMARK_CASES_FILE:
        node = node / part
    return json.loads(node.read_text(encoding="utf-8"))["cases"]


def benchmark_case(case: int) -> ShearFrame:
    """Building case ``case`` (1-4) of the RTHS benchmark (Silva et al. 2020): the 3-story, 2-bay
    frame condensed to 3 DOF, M, K and C (modal damping) as the benchmark's ``Case_N.mat`` holds them
    (``rths/data/benchmark/building_cases.json``). Cases 1 and 4: 3.6124 / 15.9966 / 38.0862 Hz;
    case 2: 3.4443 / 15.2521 / 36.3137 Hz; case 3: 3.1683 / 14.0299 / 33.4038 Hz; damping 5 / 4 / 3 / 3 %
    on every mode."""
    if isinstance(case, bool) or case not in BENCHMARK_CASES:
        raise ConfigError([("benchmark_case", f"expected one of {', '.join(map(str, BENCHMARK_CASES))}, "
                                              f"found {case!r}")])
    c = _benchmark_cases()[str(case)]
    return ShearFrame(c["M_kg"], c["C_N_s_per_m"], c["K_N_per_m"], f"benchmark_case_{case}")


# ----------------------------------------------------------------------------------------------
# config model
# ----------------------------------------------------------------------------------------------

class StructureSpec(BaseModel):
    """A structure in a study; exactly one of three forms::

        {preset: paper_3story}                      # or paper_4story
        {masses: [...], stiffnesses: [...], damping_ratios: [0.02, 0.02], damping_modes: [1, 2]}
        {M: [[...]], C: [[...]], K: [[...]]}
        {benchmark_case: 1}                         # the RTHS benchmark's building cases 1-4

    ``damping_ratios`` and ``damping_modes`` are optional in the second form (defaults shown).
    """

    model_config = STRICT_MODEL

    preset: Literal["paper_3story", "paper_4story"] | None = None
    masses: list[float] | None = Field(None, description="floor masses, floor 1 first [kg]")
    stiffnesses: list[float] | None = Field(None, description="story stiffnesses, story 1 first [N/m]")
    damping_ratios: list[float] | None = Field(None, min_length=2, max_length=2,
                                                  description="Rayleigh ratios [-] (default 0.02, 0.02)")
    damping_modes: list[int] | None = Field(None, min_length=2, max_length=2,
                                               description="fitted modes, from 1 (default 1, 2)")
    M: list[list[float]] | None = Field(None, description="mass matrix [kg]")
    C: list[list[float]] | None = Field(None, description="damping matrix [N s/m]")
    K: list[list[float]] | None = Field(None, description="stiffness matrix [N/m]")
    benchmark_case: Literal[1, 2, 3, 4] | None = Field(
        None, description="building case 1-4 of the RTHS benchmark (Silva et al. 2020): M, K, C of the 3-story "
                          "frame condensed to 3 DOF (bundled data)")
    name: str | None = Field(None, description="label (default: the preset's name)")

    @field_validator("masses", "stiffnesses")
    @classmethod
    def _positive(cls, v, info):
        if v is None:
            return v
        if not v:
            raise ValueError("expected at least one value, found an empty list")
        bad = [(i, x) for i, x in enumerate(v) if not (math.isfinite(x) and x > 0)]
        if bad:
            i, x = bad[0]
            raise ValueError(f"expected positive finite values, found {x!r} at index {i}")
        if info.field_name == "stiffnesses":
            masses = info.data.get("masses")
            if masses is not None and len(masses) != len(v):
                raise ValueError(f"expected one stiffness per story ({len(masses)} masses), found {len(v)}")
        return v

    @field_validator("benchmark_case", mode="before")
    @classmethod
    def _case_number(cls, v):
        if isinstance(v, bool):  # true == 1 in Python: not a case number
            raise ValueError("expected a building case 1, 2, 3 or 4")
        return v

    @field_validator("damping_ratios")
    @classmethod
    def _ratios(cls, v):
        if v is not None and not all(math.isfinite(z) and 0 <= z < 1 for z in v):
            raise ValueError(f"expected ratios in [0, 1), found {list(v)}")
        return v

    @field_validator("damping_modes")
    @classmethod
    def _modes(cls, v, info):
        if v is None:
            return v
        if min(v) < 1:
            raise ValueError(f"expected mode numbers >= 1, found {list(v)}")
        if v[0] == v[1]:
            raise ValueError(f"expected two different modes, found {list(v)}")
        masses = info.data.get("masses")
        if masses is not None and max(v) > len(masses):
            raise ValueError(f"mode {max(v)} is beyond the frame's {len(masses)} modes")
        return v

    @field_validator("M", "C", "K")
    @classmethod
    def _matrix(cls, v, info):
        if v is None:
            return v
        key = info.field_name
        if any(len(row) != len(v) for row in v):
            raise ValueError(f"expected a square matrix (a list of {len(v)} rows of {len(v)}), "
                             f"found row lengths {[len(row) for row in v]}")
        M = info.data.get("M")
        n = len(M) if (key != "M" and M is not None) else None
        issues = _matrix_issues(key, np.array(v, dtype=np.float64), n, definite=(key != "C"))
        if issues:
            raise ValueError(issues[0][1])
        return v

    @model_validator(mode="after")
    def _one_form(self):
        # keys given a value (a dump of a spec carries the unused forms as None)
        given = {k for k in self.model_fields_set if getattr(self, k) is not None} - {"name"}
        forms = {
            "preset": {"preset"},
            "masses/stiffnesses": {"masses", "stiffnesses", "damping_ratios", "damping_modes"},
            "M/C/K": {"M", "C", "K"},
            "benchmark_case": {"benchmark_case"},
        }
        used = [f for f, keys in forms.items() if given & keys]
        if len(used) != 1:
            found = ", ".join(sorted(given)) or "none"
            raise ValueError(f"expected exactly one of preset, masses/stiffnesses, M/C/K or benchmark_case, "
                             f"found keys: {found}")
        form = used[0]
        if form == "masses/stiffnesses":
            missing = [k for k in ("masses", "stiffnesses") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"{' and '.join(missing)}: required with masses/stiffnesses, found none")
            modes = self.damping_modes or (1, 2)
            if max(modes) > len(self.masses):
                raise ValueError(f"damping_modes: mode {max(modes)} is beyond the frame's {len(self.masses)} "
                                 f"modes (give damping_modes)")
        if form == "M/C/K":
            missing = [k for k in ("M", "C", "K") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"{', '.join(missing)}: required with M/C/K, found none")
        return self


def build_structure(spec) -> ShearFrame:
    """The :class:`ShearFrame` a :class:`StructureSpec` (or a dict of one) describes."""
    if not isinstance(spec, StructureSpec):
        spec = StructureSpec.model_validate(spec)
    if spec.preset is not None:
        frame = _PRESET_FUNCS[spec.preset]()
    elif spec.benchmark_case is not None:
        frame = benchmark_case(spec.benchmark_case)
    elif spec.masses is not None:
        frame = shear_frame(spec.masses, spec.stiffnesses, spec.damping_ratios or (0.02, 0.02),
                            spec.damping_modes or (1, 2))
    else:
        frame = explicit_frame(spec.M, spec.C, spec.K)
    return dataclasses.replace(frame, name=spec.name) if spec.name else frame


# ----------------------------------------------------------------------------------------------
# state space
# ----------------------------------------------------------------------------------------------


class StateSpace(NamedTuple):
    """x' = A x + B u, y = C x + D u (continuous time)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray


def state_space(frame: ShearFrame) -> StateSpace:
    """First-order form of ``M x'' + C x' + K x = -M iota a_g - e_1 f``.

    Parameters
    ----------
    frame : ShearFrame

    Returns
    -------
    StateSpace
        State z = [x; x'] (2n: floor displacements [m] relative to the ground, then velocities
        [m/s]); input u = [a_g [m/s^2], f [N]]; output y = x (floor displacements), D = 0::

            A = [[0, I], [-M^-1 K, -M^-1 C]],   B = [[0, 0], [-iota, -M^-1 e_1]]
    """
    n = frame.n
    Minv_K = np.linalg.solve(frame.M, frame.K)
    Minv_C = np.linalg.solve(frame.M, frame.C)
    e1 = np.zeros(n)
    e1[0] = 1.0
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_C]])
    B = np.zeros((2 * n, 2))
    B[n:, 0] = -frame.influence
    B[n:, 1] = -np.linalg.solve(frame.M, e1)
    Cy = np.hstack([np.eye(n), np.zeros((n, n))])
    return StateSpace(A, B, Cy, np.zeros((n, 2)))
