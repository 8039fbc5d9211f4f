"""A slow, obvious twin of the RTHS benchmark as published (Silva et al. 2020), written from its
Simulink model and scripts, not from rths's blocks: numpy and scipy, one tick at a time.

* the numerical substructure and the reference as continuous state spaces (M_N, C_N, K_N of the
  trial's specimen; the whole M, C, K), discretised exactly with a_g and the force held over a step
  (the matrix exponential of the augmented system);
* the transfer system (linear: the force saturation is assumed inactive, which the caller checks)
  discretised exactly with the command held;
* the sensors: x_m = x + n_d, f_m = f + n_f from one standard-normal sequence (shared) or two;
* the sample controller: A/D of y_n, the Tustin lead, D/A, e = y_p - x_m, A/D, the Tustin PI, D/A
  (``scipy.signal.bilinear`` difference equations; converters in ``fractions.Fraction``);
* the NS driven by the force measured one sample earlier (the Simulink unit delay);
* the criteria as the benchmark's evaluation script computes them (J1 over lags 0..49 by
  ``numpy.corrcoef``, ddof = 1 standard deviations, J4/J5 on x_m against the reference's floor 1).
"""

import math
from fractions import Fraction

import numpy as np
from scipy import signal as sps
from scipy.linalg import expm

LIMIT, QUANTUM = 3.8, 2.0 ** -18


def _round(v, q):
    r = Fraction(abs(v)) / Fraction(q)
    n = math.floor(r)
    if r - n >= Fraction(1, 2):
        n += 1
    return math.copysign(float(n * Fraction(q)), v)


def ad(v):
    """Saturation, then quantisation (the benchmark's A/D)."""
    return _round(max(-LIMIT, min(LIMIT, v)), QUANTUM)


def da(v):
    """Quantisation, then saturation (the benchmark's D/A)."""
    return max(-LIMIT, min(LIMIT, _round(v, QUANTUM)))


def _held(A, B, dt):
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A * dt, B * dt
    E = expm(aug)
    return E[:n, :n], E[:n, n:]


def structure_ss(M, C, K, ground_mass):
    """x = [floors; velocities], inputs (a_g, f): M x'' + C x' + K x = -ground_mass iota a_g - e_1 f."""
    n = len(M)
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.zeros((2 * n, 2))
    B[n:, 0] = -Minv @ ground_mass @ np.ones(n)
    B[n:, 1] = -Minv[:, 0]
    return A, B


def transfer_system_ss(p):
    """States (xv, xv', F, x, x') of the benchmark's plant, input u."""
    c_e = 2 * p["zeta_e"] * math.sqrt(p["k_e"] * p["m_e"])
    A = np.array([[0, 1, 0, 0, 0],
                  [-p["b2"], -p["b1"], 0, -p["a1b0"], 0],
                  [1, 0, -p["a3"], 0, -p["a2"]],
                  [0, 0, 0, 0, 1],
                  [0, 0, 1 / p["m_e"], -p["k_e"] / p["m_e"], -c_e / p["m_e"]]], float)
    B = np.array([[0], [p["a1b0"] * p["gain"]], [0], [0], [0]], float)
    return A, B


NOMINAL = {"gain": 1.0261, "a1b0": 2.1283e13, "a2": 4.2297e6, "b1": 425.0, "b2": 9.9976e4, "a3": 3.3, "m_e": 29.13,
           "k_e": 1.19e6, "zeta_e": 0.0097}


def published_run(M, C, K, ag, fs, noise_d, noise_f, plant=NOMINAL, kp=2.0, ki=95.0,
                  lead=((50.8316, 8570.40), (1.0, 8570.40))):
    """The benchmark loop with its sample controller; returns dict of (N,) / (N, n) histories."""
    n = len(M)
    dt = 1.0 / fs
    c_e = 2 * plant["zeta_e"] * math.sqrt(plant["k_e"] * plant["m_e"])
    E = np.zeros((n, n))
    ME, CE, KE = E.copy(), E.copy(), E.copy()
    ME[0, 0], CE[0, 0], KE[0, 0] = plant["m_e"], c_e, plant["k_e"]
    AdN, BdN = _held(*structure_ss(M - ME, C - CE, K - KE, M), dt)
    AdR, BdR = _held(*structure_ss(M, C, K, M), dt)
    Ap, Bp = _held(*transfer_system_ss(plant), dt)
    bl, al = sps.bilinear(lead[0], lead[1], fs)
    bp, ap = sps.bilinear([kp, ki], [1.0, 0.0], fs)
    zl = zp = 0.0  # transposed direct form II, first order
    xN, xR, xp = np.zeros(2 * n), np.zeros(2 * n), np.zeros(5)
    N = len(ag)
    out = {k: np.zeros(N) for k in ("yn", "xm", "x", "u", "F", "fm")}
    out["ns"], out["ref"] = np.zeros((N, n)), np.zeros((N, n))
    f_prev = 0.0
    for k in range(N):
        x, F = xp[3], xp[2]
        xm, fm = x + noise_d[k], F + noise_f[k]  # the specimen's force equals F (no saturation)
        out["ns"][k], out["ref"][k] = xN[:n], xR[:n]
        yq = ad(xN[0])
        y = bl[0] * yq + zl
        zl = bl[1] * yq - al[1] * y
        e = ad(da(y) - xm)
        v = bp[0] * e + zp
        zp = bp[1] * e - ap[1] * v
        u = da(v)
        for key, val in (("yn", xN[0]), ("xm", xm), ("x", x), ("u", u), ("F", F), ("fm", fm)):
            out[key][k] = val
        xp = Ap @ xp + Bp[:, 0] * u
        xN = AdN @ xN + BdN @ np.array([ag[k], f_prev])  # the unit delay: the force of t_k-1
        xR = AdR @ xR + BdR @ np.array([ag[k], 0.0])
        f_prev = fm
    return out


def benchmark_criteria(h, fs):
    """J1-J9 as the benchmark's evaluation script (F4_evaluation) computes them, unrounded."""
    xm, yn, ns, ref = h["xm"], h["yn"], h["ns"], h["ref"]
    N = len(xm)
    r = [np.corrcoef(xm[j:], yn[:N - j])[0, 1] for j in range(50)]

    def nrms(e, x):
        return 100 * np.std(e, ddof=1) / np.std(x, ddof=1)

    def peak(e, x):
        return 100 * np.max(np.abs(e)) / np.max(np.abs(x))

    return {"j1": 1e3 * int(np.argmax(r)) / fs, "j2": nrms(xm - yn, yn), "j3": peak(xm - yn, yn),
            "j4": nrms(xm - ref[:, 0], ref[:, 0]), "j5": peak(xm - ref[:, 0], ref[:, 0]),
            "j6": nrms(ns[:, 1] - ref[:, 1], ref[:, 1]), "j7": nrms(ns[:, 2] - ref[:, 2], ref[:, 2]),
            "j8": peak(ns[:, 1] - ref[:, 1], ref[:, 1]), "j9": peak(ns[:, 2] - ref[:, 2], ref[:, 2])}
