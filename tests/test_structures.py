"""Shear-frame structures (rths.structures): assembly, Rayleigh damping, presets, validation,
the config model and the first-order state-space form."""

import numpy as np
import pytest
import scipy.linalg
from pydantic import ValidationError

from rths.errors import ConfigError
from rths.structures import (
    ShearFrame,
    StructureSpec,
    build_structure,
    explicit_frame,
    paper_3story,
    paper_4story,
    rayleigh_coefficients,
    shear_frame,
    shear_stiffness,
    state_space,
)

# ----------------------------------------------------------------------------------------------
# presets against the paper and model-spec 4.3
# ----------------------------------------------------------------------------------------------


def test_paper_3story_frequencies_and_rayleigh():
    """Sec. 3.1: 3.04 / 8.51 / 12.30 Hz (paper); 3.039 / 8.514 / 12.303 Hz, alpha = 0.56283 1/s,
    beta = 5.5105e-4 s, mode 3 at 2.49 % (model-spec 4.3)."""
    f = paper_3story()
    hz = f.natural_frequencies_hz()
    np.testing.assert_allclose(hz, [3.04, 8.51, 12.30], rtol=0, atol=0.01)
    np.testing.assert_allclose(hz, [3.039, 8.514, 12.303], rtol=0, atol=5e-4)
    alpha, beta = f.rayleigh
    assert alpha == pytest.approx(0.56283, rel=2e-5)
    assert beta == pytest.approx(5.5105e-4, rel=2e-5)
    z = f.damping_ratios()
    np.testing.assert_allclose(z[:2], 0.02, rtol=1e-12)
    assert z[2] == pytest.approx(0.0249, abs=5e-5)
    np.testing.assert_array_equal(f.M, 2.05e4 * np.eye(3))
    np.testing.assert_array_equal(f.K, 3.773e7 * np.array([[2, -1, 0], [-1, 2, -1], [0, -1, 1]]))
    np.testing.assert_allclose(f.C, alpha * f.M + beta * f.K, rtol=1e-15)
    np.testing.assert_array_equal(f.influence, np.ones(3))
    assert f.name == "paper_3story" and f.n == 3


def test_paper_4story_frequencies():
    """Sec. 4.1: 3.01 / 8.68 / 13.29 / 16.31 Hz (paper). Computed: 3.0135 / 8.6771 / 13.2941 /
    16.3076 Hz, so the paper's numbers are reproduced to their 2 decimals."""
    f = paper_4story()
    hz = f.natural_frequencies_hz()
    np.testing.assert_allclose(hz, [3.01, 8.68, 13.29, 16.31], rtol=0, atol=0.01)
    np.testing.assert_allclose(hz, [3.01352, 8.67708, 13.29406, 16.30758], rtol=0, atol=1e-5)
    z = f.damping_ratios()
    np.testing.assert_allclose(z[:2], 0.02, rtol=1e-12)
    # Rayleigh over-damps the higher modes: beta omega / 2 dominates
    np.testing.assert_allclose(z[2:], [0.026108, 0.030642], atol=1e-6)
    np.testing.assert_array_equal(np.diag(f.M), 20e3)
    assert f.K[3, 3] == 5.9448e7 and f.K[0, 0] == 2 * 5.9448e7


def test_frequencies_against_closed_form():
    """Uniform shear frame (m, k, n stories): omega_j = 2 sqrt(k/m) sin((2j - 1) pi / (2 (2n + 1)))."""
    m, k = 2.05e4, 3.773e7
    for n in (1, 2, 3, 4, 7):
        # one story has one mode, too few for a Rayleigh pair: give it as matrices
        f = shear_frame([m] * n, [k] * n) if n > 1 else explicit_frame([[m]], [[0.0]], [[k]])
        j = np.arange(1, n + 1)
        omega = 2 * np.sqrt(k / m) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1)))
        np.testing.assert_allclose(f.natural_frequencies_hz(), omega / (2 * np.pi), rtol=1e-12)


# ----------------------------------------------------------------------------------------------
# assembly and Rayleigh damping
# ----------------------------------------------------------------------------------------------


def test_story_stiffness_assembly():
    K = shear_stiffness([10.0, 20.0, 30.0, 40.0])
    expect = np.array([[30, -20, 0, 0], [-20, 50, -30, 0], [0, -30, 70, -40], [0, 0, -40, 40]], dtype=float)
    np.testing.assert_array_equal(K, expect)
    f = shear_frame([1.0, 2.0, 3.0, 4.0], [10.0, 20.0, 30.0, 40.0])
    np.testing.assert_array_equal(f.M, np.diag([1.0, 2.0, 3.0, 4.0]))
    np.testing.assert_array_equal(f.K, expect)


def test_rayleigh_fits_chosen_modes():
    """Modes 1 and 3 at 5 % and 3 %: those two hit exactly; zeta(omega) = alpha/(2 omega) + beta omega/2."""
    f = shear_frame([1e4] * 5, [2e7, 1.8e7, 1.6e7, 1.4e7, 1.2e7], damping_ratios=(0.05, 0.03), damping_modes=(3, 1))
    z = f.damping_ratios()
    assert z[2] == pytest.approx(0.05, rel=1e-12)
    assert z[0] == pytest.approx(0.03, rel=1e-12)
    omega = 2 * np.pi * f.natural_frequencies_hz()
    alpha, beta = f.rayleigh
    np.testing.assert_allclose(z, alpha / (2 * omega) + beta * omega / 2, rtol=1e-12)
    a2, b2 = rayleigh_coefficients(omega[2], omega[0], 0.05, 0.03)
    assert (a2, b2) == pytest.approx((alpha, beta), rel=1e-14)


def test_shear_frame_errors_name_the_argument():
    cases = [
        (([1.0, 2.0], [1.0, 2.0, 3.0]), {}, "stiffnesses", "one stiffness per story"),
        (([1.0, -2.0, 3.0], [1.0, 2.0, 3.0]), {}, "masses[1]", "positive"),
        (([1.0, 2.0, 3.0], [1.0, 0.0, 3.0]), {}, "stiffnesses[1]", "positive"),
        (([1.0, 2.0], [1.0, float("nan")]), {}, "stiffnesses[1]", "finite"),
        (([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), {"damping_modes": (1, 4)}, "damping_modes[1]", "beyond the frame's 3"),
        (([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), {"damping_modes": (0, 2)}, "damping_modes[0]", ">= 1"),
        (([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), {"damping_modes": (2, 2)}, "damping_modes", "different"),
        (([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), {"damping_ratios": (0.02, 1.5)}, "damping_ratios[1]", "[0, 1)"),
        (([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), {"damping_ratios": (0.02,)}, "damping_ratios", "2 ratios"),
        (([1.0], [1.0]), {}, "damping_modes[1]", "beyond the frame's 1"),
        (([], []), {}, "masses", "at least one"),
    ]
    for args, kwargs, loc, text in cases:
        with pytest.raises(ConfigError) as ei:
            shear_frame(*args, **kwargs)
        assert any(where == loc and text in m for where, m in ei.value.issues), (loc, ei.value.issues)
        assert f"{loc}: " in str(ei.value)
    # every problem at once
    with pytest.raises(ConfigError) as ei:
        shear_frame([-1.0, 2.0], [1.0, 2.0, 0.0], damping_modes=(1, 5))
    assert {where for where, _ in ei.value.issues} == {"masses[0]", "stiffnesses[2]", "stiffnesses", "damping_modes[1]"}


# ----------------------------------------------------------------------------------------------
# explicit matrices
# ----------------------------------------------------------------------------------------------


def test_explicit_frame_matches_preset():
    p = paper_3story()
    e = explicit_frame(p.M.tolist(), p.C.tolist(), p.K.tolist(), name="copy")
    np.testing.assert_allclose(e.natural_frequencies_hz(), p.natural_frequencies_hz(), rtol=1e-14)
    np.testing.assert_allclose(e.damping_ratios(), p.damping_ratios(), rtol=1e-12)
    assert e.rayleigh is None and e.name == "copy"
    undamped = explicit_frame(p.M, np.zeros((3, 3)), p.K)
    np.testing.assert_array_equal(undamped.damping_ratios(), 0.0)
    with pytest.raises(ValueError):
        e.K[0, 0] = 0.0  # read-only


def test_explicit_frame_errors():
    I2, K2 = np.eye(2), np.array([[2.0, -1.0], [-1.0, 1.0]])
    cases = [
        ((np.ones((2, 3)), I2, K2), "M", "square"),
        ((I2, np.eye(3), K2), "C", "2 x 2"),
        ((I2, I2, np.eye(3)), "K", "2 x 2"),
        ((I2, I2, np.array([[2.0, -1.0], [-0.5, 1.0]])), "K", "symmetric"),
        ((np.array([[1.0, 0.0], [0.0, -1.0]]), I2, K2), "M", "positive definite"),
        ((I2, I2, np.array([[1.0, -1.0], [-1.0, 1.0]])), "K", "positive definite"),  # singular: free-free
        ((I2, -I2, K2), "C", "semi-definite"),
        ((I2, I2, np.array([[np.nan, 0.0], [0.0, 1.0]])), "K", "finite"),
        ((I2, [[1.0, 0.0], [0.0]], K2), "C", "matrix of numbers"),
    ]
    for (M, C, K), loc, text in cases:
        with pytest.raises(ConfigError) as ei:
            explicit_frame(M, C, K)
        assert any(where == loc and text in m for where, m in ei.value.issues), (loc, text, ei.value.issues)


# ----------------------------------------------------------------------------------------------
# config model
# ----------------------------------------------------------------------------------------------


def test_structure_spec_forms():
    p3 = build_structure(StructureSpec(preset="paper_3story"))
    np.testing.assert_array_equal(p3.K, paper_3story().K)
    p4 = build_structure({"preset": "paper_4story", "name": "hit"})
    assert p4.name == "hit" and p4.n == 4
    sf = build_structure({"masses": [2.05e4] * 3, "stiffnesses": [3.773e7] * 3})
    np.testing.assert_allclose(sf.C, paper_3story().C, rtol=1e-15)  # defaults 2 % on modes 1-2
    sf2 = build_structure({"masses": [1e4] * 3, "stiffnesses": [2e7] * 3, "damping_ratios": [0.05, 0.05],
                           "damping_modes": [1, 3]})
    np.testing.assert_allclose(sf2.damping_ratios()[[0, 2]], 0.05, rtol=1e-12)
    p = paper_3story()
    ex = build_structure({"M": p.M.tolist(), "C": p.C.tolist(), "K": p.K.tolist()})
    np.testing.assert_allclose(ex.natural_frequencies_hz(), p.natural_frequencies_hz(), rtol=1e-14)


def _locs(excinfo):
    return [(e["loc"], e["msg"]) for e in excinfo.value.errors()]


@pytest.mark.parametrize("raw, loc, text", [
    ({"masses": [1.0, 2.0], "stiffnesses": [1.0, 2.0, 3.0]}, ("stiffnesses",), "one stiffness per story"),
    ({"masses": [1.0, 0.0], "stiffnesses": [1.0, 2.0]}, ("masses",), "index 1"),
    ({"masses": [1.0, 2.0], "stiffnesses": [1.0, -2.0]}, ("stiffnesses",), "positive"),
    ({"masses": [1.0, 2.0], "stiffnesses": [1.0, 2.0], "damping_modes": [1, 3]}, ("damping_modes",),
     "mode 3 is beyond the frame's 2"),
    ({"masses": [1.0, 2.0], "stiffnesses": [1.0, 2.0], "damping_modes": [2, 2]}, ("damping_modes",), "different"),
    ({"masses": [1.0, 2.0], "stiffnesses": [1.0, 2.0], "damping_ratios": [0.02, -0.1]}, ("damping_ratios",), "[0, 1)"),
    ({"masses": [1.0, 2.0], "stiffnesses": [1.0, 2.0], "damping_ratios": [0.02]}, ("damping_ratios",), "at least 2"),
    ({"masses": [1.0, 2.0], "stiffnesses": [1.0, 2.0], "damping_modes": [1, 2, 3]}, ("damping_modes",), "at most 2"),
    ({"masses": [1.0], "stiffnesses": [1.0]}, (), "damping_modes: mode 2 is beyond"),
    ({"masses": [1.0, 2.0]}, (), "stiffnesses: required"),
    ({"preset": "paper_5story"}, ("preset",), ""),
    ({"preset": "paper_3story", "masses": [1.0]}, (), "exactly one of"),
    ({}, (), "exactly one of"),
    ({"preset": "paper_3story", "mass": 1}, ("mass",), ""),
    ({"M": [[1.0, 0.0], [0.0, 1.0]], "C": [[0.0]], "K": [[2.0, -1.0], [-1.0, 1.0]]}, ("C",), "2 x 2"),
    ({"M": [[1.0, 0.0], [0.0, 1.0]], "C": [[0.0, 0.0], [0.0, 0.0]], "K": [[2.0, -1.0], [-1.5, 1.0]]}, ("K",),
     "symmetric"),
    ({"M": [[1.0, 0.0], [0.0, 0.0]], "C": [[0.0, 0.0], [0.0, 0.0]], "K": [[2.0, -1.0], [-1.0, 1.0]]}, ("M",),
     "positive definite"),
    ({"M": [[1.0, 0.0], [0.0]], "C": [[0.0, 0.0], [0.0, 0.0]], "K": [[2.0, -1.0], [-1.0, 1.0]]}, ("M",), "square"),
    ({"M": [[1.0]], "K": [[1.0]]}, (), "C: required"),
])
def test_structure_spec_errors_name_the_field(raw, loc, text):
    with pytest.raises(ValidationError) as ei:
        StructureSpec.model_validate(raw)
    errs = _locs(ei)
    assert any(where == loc and text in m for where, m in errs), errs


def test_structure_spec_is_frozen():
    s = StructureSpec(preset="paper_3story")
    with pytest.raises(ValidationError):
        s.preset = "paper_4story"


# ----------------------------------------------------------------------------------------------
# state space
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("frame", [paper_3story(), paper_4story(),
                                   shear_frame([3e4, 2e4, 1e4], [5e7, 4e7, 3e7], (0.05, 0.03), (1, 3))],
                         ids=["3story", "4story", "uneven"])
def test_state_space_eigenvalues(frame):
    """Classical damping: lambda = -zeta omega +- i omega sqrt(1 - zeta^2), so abs(lambda) = omega
    and -Re(lambda) / abs(lambda) = zeta for every mode."""
    ss = state_space(frame)
    n = frame.n
    assert ss.A.shape == (2 * n, 2 * n) and ss.B.shape == (2 * n, 2)
    assert ss.C.shape == (n, 2 * n) and ss.D.shape == (n, 2)
    lam = np.linalg.eigvals(ss.A)
    upper = lam[lam.imag > 0]
    upper = upper[np.argsort(np.abs(upper))]
    assert len(upper) == n
    np.testing.assert_allclose(np.abs(upper) / (2 * np.pi), frame.natural_frequencies_hz(), rtol=1e-10)
    np.testing.assert_allclose(-upper.real / np.abs(upper), frame.damping_ratios(), rtol=1e-9)


def test_state_space_inputs_and_signs():
    """Static response (DC gain -C A^-1 B): a_g gives x = -K^-1 M iota a_g, a force at floor 1
    gives x = -K^-1 e_1 f; the accelerations (lower rows) match M^-1 of the right-hand side."""
    f = shear_frame([3e4, 2e4, 1e4], [5e7, 4e7, 3e7])
    ss = state_space(f)
    dc = -ss.C @ np.linalg.solve(ss.A, ss.B) + ss.D
    e1 = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(dc[:, 0], -np.linalg.solve(f.K, f.M @ np.ones(3)), rtol=1e-12)
    np.testing.assert_allclose(dc[:, 1], -np.linalg.solve(f.K, e1), rtol=1e-12)
    # x'' for a state z and inputs u, from the equation of motion directly
    rng = np.random.default_rng(1)
    z, u = rng.standard_normal(6), np.array([0.7, -3.0e4])
    x, v = z[:3], z[3:]
    xdd = np.linalg.solve(f.M, -f.M @ np.ones(3) * u[0] - e1 * u[1] - f.C @ v - f.K @ x)
    np.testing.assert_allclose((ss.A @ z + ss.B @ u)[3:], xdd, rtol=1e-12)
    np.testing.assert_array_equal((ss.A @ z)[:3], v)


def test_modes_mass_normalised():
    f = paper_4story()
    omega, phi = f.modes()
    np.testing.assert_allclose(phi.T @ f.M @ phi, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(phi.T @ f.K @ phi, np.diag(omega**2), rtol=1e-10, atol=1e-6)
    assert isinstance(f, ShearFrame)
    np.testing.assert_allclose(omega**2, scipy.linalg.eigvalsh(f.K, f.M), rtol=1e-14)
