"""Slow, obvious twins of the rths numba kernels, written from the equations (not the kernels).

Sources: the model specification (docs/model.md) sections 0-4 and the seed paper (eqs. 11-13, 18-21, 26).

* :func:`plant_rhs` -- eqs. A1-A7 with the spool hard stop (spec 1.2) and the Bouc-Wen
  damper (spec 2.1), in plain Python floats.
* :func:`rk4_tick` -- classical RK4, ``n_sub`` fixed sub-steps per tick, command held (ZOH).
* :func:`im_naive` -- the inverse model ``sum_j c_j nabla^j t_k / Delta^j`` from explicit
  repeated backward differences (``numpy.diff``), not from pre-combined weights.
* :class:`NaiveZohModel` -- the nominal model discretised by the matrix exponential of the
  augmented system ``[[A, B], [0, 0]] T`` on a controllable-canonical realisation built here.
* :func:`kf_update_naive` -- eqs. 11-13 in matrix form.
* :func:`naive_tracking` -- spec 0 timing with spec 3.3 "Per tick".
* :func:`naive_indicators` -- J1-J3 (spec 4.1) by an explicit loop over lags.
"""

import math

import numpy as np
from scipy.linalg import expm

# ----------------------------------------------------------------------------------------------
# plant (spec 1.2, 2.1)
# ----------------------------------------------------------------------------------------------


class NaivePlant:
    """Plain-float constants read straight from a :class:`rths.plant.PlantParams`."""

    def __init__(self, pp):
        a, dm = pp.actuator, pp.damper
        self.CF, self.GP, self.GD = a.CF, a.GP, a.GD
        self.x_vmax, self.K_vp, self.tau_vp, self.A_v, self.K3 = a.x_vmax, a.K_vp, a.tau_vp, a.A_v, a.K3
        self.K_v, self.p_s, self.C_l, self.K_a, self.A = a.K_v, a.p_s, a.C_l, a.K_a, a.A
        self.m, self.c_p = a.m, a.c_p
        self.C, self.beta, self.gamma, self.n = dm.C, dm.beta, dm.gamma, dm.n
        if not dm.enabled:  # no damper: no force and no Bouc-Wen dynamics
            self.C = self.beta = self.gamma = 0.0
        if dm.enabled:
            # spec 2.1: zeta(i) = zeta_a + zeta_b (i - 1.2 i_max)^2, lambda(i) = lambda_a + lambda_b i
            self.zeta = dm.zeta_a + dm.zeta_b * (dm.i - 1.2 * dm.i_max) ** 2
            self.lam = dm.lambda_a + dm.lambda_b * dm.i
        else:
            self.zeta = 0.0
            self.lam = 0.0
        self.stroke_limit = pp.stroke_limit


def _sgn(x):
    if x > 0:
        return 1.0
    if x < 0:
        return -1.0
    return 0.0


def damper_force(v, E, pl):
    """A7: f_MR = zeta E_v + lambda v."""
    return pl.zeta * E + pl.lam * v


def bouc_wen(v, E, pl):
    """dE_v/dt = C v - beta v |E|^n - gamma |v| |E|^(n-1) E (spec 2.1)."""
    return pl.C * v - pl.beta * v * abs(E) ** pl.n - pl.gamma * abs(v) * abs(E) ** (pl.n - 1) * E


def plant_rhs(s, xc, pl, xc_dot=0.0):
    """Time derivative of (q_p, x_v, p_L, x, v, E_v) for the command ``xc`` (A1-A7).

    ``xc_dot`` is the command rate (0 for a held command); it only enters through GD.
    """
    qp, xv, pL, x, v, E = s
    # A1 servo-controller (CF on both command and feedback), e = x_c - x
    u_sv = pl.GP * pl.CF * (xc - x) + pl.GD * pl.CF * (xc_dot - v)
    # A2 pilot stage
    dqp = (pl.K_vp * (u_sv - pl.K3 * xv) - qp) / pl.tau_vp
    # A3 main spool with hard stop: no motion outward once at the stop
    dxv = qp / pl.A_v
    if xv >= pl.x_vmax and dxv > 0:
        dxv = 0.0
    if xv <= -pl.x_vmax and dxv < 0:
        dxv = 0.0
    # A4 orifice
    QL = pl.K_v * (xv / pl.x_vmax) * math.sqrt(max(0.0, 1.0 - _sgn(xv) * pL / pl.p_s))
    # A5 continuity
    dpL = (QL - pl.A * v - pl.C_l * pL) / pl.K_a
    # A6 piston + load, A7 damper
    dv = (pl.A * pL - damper_force(v, E, pl) - pl.c_p * v) / pl.m
    dx = v
    dE = bouc_wen(v, E, pl)
    return [dqp, dxv, dpL, dx, dv, dE]


def rk4_tick(s, xc, n_sub, dt_tick, pl):
    """Advance the state list ``s`` over one tick with the command held; returns a new list.

    Classical RK4 with ``n_sub`` equal steps; after each step the spool is clamped to its stops.
    """
    h = dt_tick / n_sub
    s = list(s)
    for _ in range(n_sub):
        k1 = plant_rhs(s, xc, pl)
        k2 = plant_rhs([si + 0.5 * h * ki for si, ki in zip(s, k1)], xc, pl)
        k3 = plant_rhs([si + 0.5 * h * ki for si, ki in zip(s, k2)], xc, pl)
        k4 = plant_rhs([si + h * ki for si, ki in zip(s, k3)], xc, pl)
        s = [si + h / 6.0 * (a + 2 * b + 2 * c + d) for si, a, b, c, d in zip(s, k1, k2, k3, k4)]
        s[1] = min(max(s[1], -pl.x_vmax), pl.x_vmax)
    return s


# ----------------------------------------------------------------------------------------------
# inverse model, nominal model, Kalman filter (spec 3.1-3.3, paper eqs. 11-13, 18, 26)
# ----------------------------------------------------------------------------------------------


def inverse_coeffs_naive(num, den):
    """c_j = a_j / b0 for G0 = b0 / (s^n + ... + a0), lowest derivative first."""
    lead = float(den[0])
    b0 = float(num[-1]) / lead
    den = [float(v) / lead for v in den]
    n = len(den) - 1
    # den[i] multiplies s^(n-i): a_j = den[n - j]
    return [den[n - j] / b0 for j in range(n + 1)]


def im_naive(seq, k, c, L, fs):
    """IM output at tick k: sum_j c_j nabla_L^j seq_k / Delta^j, seq = 0 before index 0."""
    n = len(c) - 1
    delta = L / fs
    # samples seq_{k-nL}, ..., seq_{k-L}, seq_k (zero before the start)
    window = np.array([seq[i] if i >= 0 else 0.0 for i in range(k - n * L, k + 1, L)], dtype=float)
    out = 0.0
    for j in range(n + 1):
        nabla_j = np.diff(window, j)[-1]  # j-th backward difference ending at tick k
        out += c[j] * nabla_j / delta**j
    return out


class NaiveZohModel:
    """ZOH discretisation of b0 / (s^n + a_{n-1} s^{n-1} + ... + a0) at ``fs``.

    Controllable canonical form (z1 = y/b0, z_{i+1} = z_i'), discretised with the matrix
    exponential of the augmented matrix. Output y_k = C z_k (no feed-through).
    """

    def __init__(self, num, den, fs):
        lead = float(den[0])
        b0 = float(num[-1]) / lead
        den = np.asarray(den, float) / lead
        n = len(den) - 1
        A = np.zeros((n, n))
        for i in range(n - 1):
            A[i, i + 1] = 1.0
        A[n - 1, :] = -den[::-1][:n]  # -[a0, a1, ..., a_{n-1}]
        B = np.zeros(n)
        B[n - 1] = 1.0
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = A
        M[:n, n] = B
        E = expm(M / fs)
        self.Ad = E[:n, :n]
        self.Bd = E[:n, n]
        self.C = np.zeros(n)
        self.C[0] = b0
        self.z = np.zeros(n)

    def output(self):
        return float(self.C @ self.z)

    def advance(self, u):
        self.z = self.Ad @ self.z + self.Bd * u

    def transfer_function(self):
        """(num, den) of the discrete model in z, highest power first (for checks)."""
        from scipy.signal import ss2tf

        num, den = ss2tf(self.Ad, self.Bd.reshape(-1, 1), self.C.reshape(1, -1), np.zeros((1, 1)))
        return np.ravel(num), np.ravel(den)


def kf_update_naive(xhat, P, h, z, R):
    """Eqs. 11-13: K = P h / (h'P h + R); x += K (z - h'x); P = (I - K h') P.

    Returns new (xhat, P, innovation); the inputs are not modified.
    """
    xhat = np.asarray(xhat, float)
    P = np.asarray(P, float)
    h = np.asarray(h, float).reshape(-1, 1)
    q = len(xhat)
    innov = float(z - (h.T @ xhat.reshape(-1, 1))[0, 0])
    K = P @ h / float((h.T @ P @ h)[0, 0] + R)
    xnew = xhat + (K * innov).ravel()
    Pnew = (np.eye(q) - K @ h.T) @ P
    return xnew, Pnew, innov


# ----------------------------------------------------------------------------------------------
# closed loop (spec 0 timing, spec 3.3 "Per tick", spec 3.4)
# ----------------------------------------------------------------------------------------------


def naive_tracking(d, fs, n_sub, plant_params, controller_spec, ns=None, ag=None):
    """Track ``d`` through the plant with the controller of ``controller_spec`` (plain Python).

    With ``ns`` (a :class:`NaiveFrame`) and ``ag`` this is virtual RTHS: ``d`` (written) is
    the NS floor-1 displacement at t_k, and the NS is advanced after the plant with ``ag[k]``
    and the force measured at t_k; the returned dict gains ``floors``.

    Returns a dict of arrays truncated at a divergence (non-finite value, or |x| beyond the
    stroke limit): ``dm, dc, dff, r, da, dfb, force, xhat`` (N, q) and ``n`` (ticks done),
    ``status`` ("ok"/"diverged").
    """
    d = np.asarray(d, float)
    N = len(d)
    pl = NaivePlant(plant_params)
    spec = controller_spec
    kind = spec.type
    dt = 1.0 / fs

    dm = np.full(N, np.nan)
    force = np.full(N, np.nan)
    dc = np.zeros(N)
    dff = np.zeros(N)
    r = np.zeros(N)
    da = np.zeros(N)
    dfb = np.zeros(N)

    if kind == "pe":
        eta = spec.delay_ms * 1e-3 * fs
        # Lagrange basis on the nodes 0, -1, .., -order evaluated at eta
        nodes = list(range(0, -spec.order - 1, -1))
        pe_w = [math.prod((eta - xj) / (xi - xj) for xj in nodes if xj != xi) for xi in nodes]
    elif kind == "kf_adc":
        theta = np.array(spec.theta0, float)
        if spec.P0 == "theta0_squared":
            P_adc = np.diag(theta**2)
        elif isinstance(spec.P0, list):
            P_adc = np.diag(np.array(spec.P0, float))
        else:
            P_adc = spec.P0 * np.eye(spec.q)
    elif kind != "none":
        num, den = spec.nominal.transfer_function()
        c = inverse_coeffs_naive(num, den)
        L = spec.spacing
        nominal = NaiveZohModel(num, den, fs)
    q = spec.q if kind in ("aem_ac", "proposed", "kf_adc") else 0
    xhat_hist = np.zeros((N, q))
    if q and kind != "kf_adc":
        eq24 = [-0.0178, 0.0169, -0.0035, 0.0048]  # paper eq. 24
        xhat = np.zeros(q) if spec.x0 is None else np.array(eq24 if spec.x0 == "paper_eq24" else spec.x0, float)
        P = np.diag(np.array(spec.P0, float)) if isinstance(spec.P0, list) else spec.P0 * np.eye(q)
        # eq. 23: B_f = Q_f B_0
        xhat, P, R_kf = spec.qf_x0 * xhat, spec.qf_P0 * P, spec.qf_R * spec.R
        S = 0.0

    def past_commands(first):
        # [dc_first, dc_first-1, ..., dc_first-q+1], zero before the start
        return np.array([dc[i] if i >= 0 else 0.0 for i in range(first, first - q, -1)])

    s = [0.0] * 6
    status = "ok"
    n_done = N
    floors = []
    for k in range(N):
        # 1. read the sensor: d^m_k = x(t_k)
        y = s[3]
        dm[k] = y
        force[k] = damper_force(s[4], s[5], pl)
        if not (math.isfinite(y) and math.isfinite(force[k])) or abs(y) > pl.stroke_limit:
            status, n_done = "diverged", k
            break
        if ns is not None:
            floors.append(ns.displacements())
            d[k] = floors[-1][0]
        # 2.-3. desired d_k -> command d^c_k
        if kind == "none":
            u = d[k]
        elif kind == "im":
            dff[k] = im_naive(d, k, c, L, fs)
            u = dff[k]
        elif kind == "pe":
            u = sum(w * (d[k - i] if k - i >= 0 else 0.0) for i, w in enumerate(pe_w))
        elif kind == "kf_adc":
            lag = spec.spacing
            if k >= 1:  # theta from d^c_{k-1} ~ theta' [d^m_k, d^m_{k-L}, ...]
                h = np.array([dm[k - j * lag] if k - j * lag >= 0 else 0.0 for j in range(q)])
                theta, P_adc, _ = kf_update_naive(theta, P_adc, h, dc[k - 1], spec.R)
            u = sum(theta[j] * (d[k - j * lag] if k - j * lag >= 0 else 0.0) for j in range(q))
            xhat_hist[k] = theta
        else:
            de = y - nominal.output()
            if spec.regressor == "causal":
                xhat, P, _ = kf_update_naive(xhat, P, past_commands(k - 1), de, R_kf)
            dff[k] = im_naive(d, k, c, L, fs)
            r[k] = -im_naive(dff, k, c, L, fs)
            da[k] = sum(xhat[j] * (r[k - j] if k - j >= 0 else 0.0) for j in range(q))
            if kind == "proposed":
                xi = d[k] - y
                S += xi * (dt if spec.integral == "dt" else 1.0)
                dfb[k] = spec.kp * xi + spec.ki * S
            u = dff[k] + da[k] + dfb[k]
        dc[k] = u
        if not math.isfinite(u):
            status, n_done = "diverged", k
            break
        if kind in ("aem_ac", "proposed"):
            nominal.advance(u)
            if spec.regressor == "ahead":
                xhat, P, _ = kf_update_naive(xhat, P, past_commands(k), de, R_kf)
            xhat_hist[k] = xhat
        # 4. hold d^c_k over [t_k, t_k+1) while the plant is integrated
        s = rk4_tick(s, u, n_sub, dt, pl)
        if ns is not None:
            ns.advance(ag[k], force[k])

    n = n_done
    out = {
        "dm": dm[:n], "dc": dc[:n], "dff": dff[:n], "r": r[:n], "da": da[:n], "dfb": dfb[:n],
        "force": force[:n], "xhat": xhat_hist[:n], "n": n, "status": status,
    }
    if ns is not None:
        out["floors"] = np.array(floors)
    return out


# ----------------------------------------------------------------------------------------------
# shear frame and reference structure (spec 4.3-4.4)
# ----------------------------------------------------------------------------------------------


class NaiveFrame:
    """M x'' + C x' + K x = -M iota a_g - e_1 f, stepped at ``fs`` from rest.

    ``cdm``: (M/dt^2 + C/(2dt)) x_{k+1} = F_k - (K - 2M/dt^2) x_k - (M/dt^2 - C/(2dt)) x_{k-1},
    with x_{-1} = dt^2/2 * (-iota a_g(0)); solved every step.
    ``zoh``: z_{k+1} = e^{A dt} z_k + int_0^dt e^{A s} ds B u_k (the augmented-matrix exponential).
    """

    def __init__(self, M, C, K, fs, integrator, ag0, ground_mass=None):
        self.M, self.C, self.K = (np.array(X, float) for X in (M, C, K))
        self.n = len(self.M)
        # the mass the ground acceleration acts on: M, or the whole structure's for a partitioned NS
        self.Mg = self.M if ground_mass is None else np.array(ground_mass, float)
        load = np.linalg.solve(self.M, self.Mg @ np.ones(self.n))
        self.dt = 1.0 / fs
        self.integrator = integrator
        self.x = np.zeros(self.n)
        self.v = np.zeros(self.n)
        self.x_prev = 0.5 * self.dt**2 * (-load * ag0) if integrator == "cdm" else np.zeros(self.n)
        if integrator == "zoh":
            n = self.n
            Minv = np.linalg.inv(self.M)
            A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ self.K, -Minv @ self.C]])
            B = np.zeros((2 * n, 2))
            B[n:, 0] = -load
            B[n:, 1] = -Minv[:, 0]
            aug = np.zeros((2 * n + 2, 2 * n + 2))
            aug[: 2 * n, : 2 * n] = A * self.dt
            aug[: 2 * n, 2 * n:] = B * self.dt
            E = expm(aug)
            self.Ad, self.Bd = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n:]

    def displacements(self):
        return self.x.copy()

    def floor1_velocity(self):
        return self.v[0] if self.integrator == "zoh" else (self.x[0] - self.x_prev[0]) / self.dt

    def advance(self, a_g, f):
        if self.integrator == "cdm":
            dt = self.dt
            F = -self.Mg @ np.ones(self.n) * a_g
            F[0] -= f
            lhs = self.M / dt**2 + self.C / (2 * dt)
            rhs = F - (self.K - 2 * self.M / dt**2) @ self.x - (self.M / dt**2 - self.C / (2 * dt)) @ self.x_prev
            self.x_prev, self.x = self.x, np.linalg.solve(lhs, rhs)
        else:
            z = np.concatenate([self.x, self.v])
            z = self.Ad @ z + self.Bd @ np.array([a_g, f])
            self.x_prev = self.x
            self.x, self.v = z[: self.n], z[self.n:]


def naive_reference(frame: NaiveFrame, ag, n_sub, pl):
    """The reference structure: the damper model driven by floor 1 (its variable E_v integrated
    with RK4 at the mean floor-1 velocity of each step). Returns (floors (N, n), force (N,))."""
    E = 0.0
    floors, force = [], []
    for k in range(len(ag)):
        x1, x1_prev = frame.x[0], frame.x_prev[0]
        v_mean = (x1 - x1_prev) / frame.dt
        h = frame.dt / n_sub
        for _ in range(n_sub):
            k1 = bouc_wen(v_mean, E, pl)
            k2 = bouc_wen(v_mean, E + 0.5 * h * k1, pl)
            k3 = bouc_wen(v_mean, E + 0.5 * h * k2, pl)
            k4 = bouc_wen(v_mean, E + h * k3, pl)
            E += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        f = damper_force(frame.floor1_velocity(), E, pl)
        floors.append(frame.displacements())
        force.append(f)
        frame.advance(ag[k], f)
    return np.array(floors), np.array(force)


# ----------------------------------------------------------------------------------------------
# indicators (spec 4.1)
# ----------------------------------------------------------------------------------------------


def naive_delay(d, dm, max_lag, nonnegative=False, coefficient=False):
    """argmax over lags h of sum_k d_k dm_{k+h} (or the correlation coefficient).

    Ties: the smallest |h| wins, then the negative one.
    """
    n = len(d)
    best_h, best = None, None
    for h in range(0 if nonnegative else -max_lag, max_lag + 1):
        pairs = [(d[k], dm[k + h]) for k in range(n) if 0 <= k + h < n]
        a = np.array([p[0] for p in pairs])
        b = np.array([p[1] for p in pairs])
        if coefficient:
            num = np.sum((a - a.mean()) * (b - b.mean()))
            den = math.sqrt(np.sum((a - a.mean()) ** 2) * np.sum((b - b.mean()) ** 2))
            val = num / den if den > 0 else -math.inf
        else:
            val = sum(x * y for x, y in pairs)
        if best is None or val > best or (val == best and (abs(h), h) < (abs(best_h), best_h)):
            best, best_h = val, h
    return best_h


def naive_indicators(d, dm, fs, max_lag, profile="seed"):
    """J1 [ms], J2 [%], J3 [%] of spec 4.1 (seed) or the silva2020 variant."""
    d = np.asarray(d, float)
    dm = np.asarray(dm, float)
    e = d - dm
    if profile == "seed":
        h = naive_delay(d, dm, max_lag)
        j2 = 100 * math.sqrt(sum(x * x for x in e) / sum(x * x for x in d))
    else:
        h = naive_delay(d, dm, max_lag, nonnegative=True, coefficient=True)
        j2 = 100 * np.std(e) / np.std(d)
    j3 = 100 * max(abs(x) for x in e) / max(abs(x) for x in d)
    return 1e3 * h / fs, j2, j3


# ----------------------------------------------------------------------------------------------
# MR damper along a displacement path (damper fitting)
# ----------------------------------------------------------------------------------------------


def naive_bouc_wen_path(x, C, beta, gamma, n, E0=0.0):
    """E_v at each sample of the displacement ``x``: dE/dx = C - beta |E|^n - gamma sgn(dx) |E|^(n-1) E
    (model-spec 2.1 divided by v), integrated in x over each straight increment by scipy's
    adaptive RK45 at tight tolerance (not the kernel's fixed RK4 in time)."""
    from scipy.integrate import solve_ivp

    out = [E0]
    E = E0
    for k in range(1, len(x)):
        dx = x[k] - x[k - 1]
        if dx == 0:
            out.append(E)
            continue
        sg = 1.0 if dx > 0 else -1.0

        def rhs(_, e, sg=sg):  # this step's sign, bound (solve_ivp calls it within the step)
            a = abs(e[0])
            return [C - beta * a ** n - gamma * sg * a ** (n - 1) * e[0]]

        sol = solve_ivp(rhs, (x[k - 1], x[k]), [E], rtol=1e-11, atol=1e-13, method="RK45")
        E = float(sol.y[0, -1])
        out.append(E)
    return np.asarray(out)


# ----------------------------------------------------------------------------------------------
# the adaptive time series compensator (Chae et al. 2013)
# ----------------------------------------------------------------------------------------------


class NaiveAts:
    """ATS written from the paper's description, plain Python: the low-pass filter as scipy's
    zpk -> state space -> ZOH (another realisation than the block's cascade), the derivatives by
    explicit backward differences, the window fit by ``numpy.linalg.lstsq`` on the window matrix.
    ``step(k, d_hist, dm)`` returns the command d^c_k."""

    def __init__(self, spec, fs):
        from scipy import signal as sps

        self.fs = fs
        self.sn = max(1, int(round(spec.update_interval_s * fs)))
        self.nl = max(3, int(math.floor(spec.window_s * fs)))
        self.threshold = spec.threshold_m
        a2 = spec.a2 if spec.a2 is not None else spec.a1 ** 2 / 2
        self.A = [spec.a0, spec.a1, a2]
        self.lo = [spec.a0_range[0], spec.a1_range[0], spec.a2_range[0]]
        self.hi = [spec.a0_range[1], spec.a1_range[1], spec.a2_range[1]]
        self.max_step = [r * self.sn / fs for r in spec.mrc]
        z, p, k = sps.butter(spec.filter_order, 2 * math.pi * spec.filter_cutoff_hz, analog=True, output="zpk")
        A, B, C, D = sps.zpk2ss(z, p, k)
        Ad, Bd, Cd, _, _ = sps.cont2discrete((A, B, C, D), 1.0 / fs, method="zoh")
        self.Ad, self.Bd, self.Cd = Ad, Bd[:, 0], Cd[0]
        self.zx = np.zeros(len(self.Bd))
        self.zu = np.zeros(len(self.Bd))
        self.xf, self.uf = [], []
        self.trigger = None
        self.history = []

    def step(self, k, d, dm):
        fs = self.fs
        self.xf.append(float(self.Cd @ self.zx))
        self.uf.append(float(self.Cd @ self.zu))
        self.zx = self.Ad @ self.zx + self.Bd * dm
        if self.trigger is None and abs(d[k]) > self.threshold:
            self.trigger = k
        if self.trigger is not None and k > self.trigger and (k - self.trigger) % self.sn == 0:
            j0 = max(0, k - self.nl + 1)
            rows = []
            for j in range(j0, k + 1):
                x = self.xf[j]
                x1 = self.xf[j - 1] if j >= 1 else 0.0
                x2 = self.xf[j - 2] if j >= 2 else 0.0
                rows.append([x, (x - x1) * fs, (x - 2 * x1 + x2) * fs * fs])
            X = np.array(rows)
            if np.linalg.matrix_rank(X) == 3:
                fit = np.linalg.lstsq(X, np.array(self.uf[j0:k + 1]), rcond=None)[0]
                for i in range(3):
                    move = min(max(fit[i] - self.A[i], -self.max_step[i]), self.max_step[i])
                    self.A[i] = min(max(self.A[i] + move, self.lo[i]), self.hi[i])
        d1 = d[k - 1] if k >= 1 else 0.0
        d2 = d[k - 2] if k >= 2 else 0.0
        u = self.A[0] * d[k] + self.A[1] * (d[k] - d1) * fs + self.A[2] * (d[k] - 2 * d1 + d2) * fs * fs
        self.zu = self.Ad @ self.zu + self.Bd * u
        self.history.append(list(self.A))
        return u


class NaiveAtsOpenFresco:
    """ATS as OpenFresco's Simulink block computes it (HybridControllerD2D2.slx), plain Python from
    its description: the low-pass filter as :class:`NaiveAts` builds it (scipy's zpk -> state
    space -> ZOH), or the matrices ``filt = (Ad, Bd, Cd)`` given; the two derivatives as two
    discrete derivatives (previous input 0); the window as arrays of every SN-th of the Nl samples
    before tick k, zero-padded before the start; ``numpy.linalg.solve`` (LAPACK LU with partial
    pivoting) of the normal equations; per tick once the filtered |d^m| has exceeded the threshold.
    ``step(k, d_hist, dm)`` returns d^c_k; ``rows`` holds the window indices of the last update."""

    def __init__(self, spec, fs, filt=None):
        from scipy import signal as sps

        self.fs = fs
        self.sn = max(1, int(round(spec.update_interval_s * fs)))
        self.nl = max(3, int(math.floor(spec.window_s * fs)))
        self.threshold = spec.threshold_m
        a2 = spec.a2 if spec.a2 is not None else spec.a1 ** 2 / 2
        self.A0 = np.array([spec.a0, spec.a1, a2])
        self.A = self.A0.copy()
        self.lo = np.array([spec.a0_range[0], spec.a1_range[0], spec.a2_range[0]])
        self.hi = np.array([spec.a0_range[1], spec.a1_range[1], spec.a2_range[1]])
        self.mrc = np.array(spec.mrc, dtype=float)  # per tick
        if filt is None:
            z, p, k = sps.butter(spec.filter_order, 2 * math.pi * spec.filter_cutoff_hz, analog=True, output="zpk")
            A, B, C, D = sps.zpk2ss(z, p, k)
            Ad, Bd, Cd, _, _ = sps.cont2discrete((A, B, C, D), 1.0 / fs, method="zoh")
            filt = (Ad, Bd[:, 0], Cd[0])
        self.Ad, self.Bd, self.Cd = (np.asarray(m, dtype=float) for m in filt)
        self.zx = np.zeros(len(self.Bd))
        self.zu = np.zeros(len(self.Bd))
        self.xf, self.xfd, self.xfdd, self.uf = [], [], [], []
        self.triggered = False
        self.rows = None
        self.fallbacks = 0
        self.history = []

    def _window(self, seq, rows):
        return np.array([seq[j] if j >= 0 else 0.0 for j in rows])

    def step(self, k, d, dm):
        fs = self.fs
        xf = float(self.Cd @ self.zx)
        self.uf.append(float(self.Cd @ self.zu))
        self.zx = self.Ad @ self.zx + self.Bd * dm
        xfd = (xf - (self.xf[-1] if self.xf else 0.0)) * fs
        xfdd = (xfd - (self.xfd[-1] if self.xfd else 0.0)) * fs
        self.xf.append(xf)
        self.xfd.append(xfd)
        self.xfdd.append(xfdd)
        if abs(xf) > self.threshold:
            self.triggered = True
        if self.triggered:
            rows = [k - self.nl + i for i in range(0, self.nl, self.sn)]  # MATLAB's 1:SN:Nl of the delay line
            self.rows = rows
            X = np.column_stack([self._window(self.xf, rows), self._window(self.xfd, rows),
                                 self._window(self.xfdd, rows)])
            Y = self._window(self.uf, rows)
            try:
                with np.errstate(over="ignore", invalid="ignore"):  # a huge row: inf in G, NaN in the fit
                    fit = np.linalg.solve(X.T @ X, X.T @ Y)
            except np.linalg.LinAlgError:  # an exactly singular G: MATLAB's G\b gives inf or NaN
                fit = np.full(3, np.nan)
            if not np.all(np.isfinite(fit)):
                fit = self.A0.copy()
                self.fallbacks += 1
            new = fit.copy()
            for i in range(3):
                if abs(fit[i] - self.A[i]) > self.mrc[i]:
                    new[i] = self.A[i] + np.sign(fit[i] - self.A[i]) * self.mrc[i]
            self.A = np.minimum(np.maximum(new, self.lo), self.hi)
        d1 = d[k - 1] if k >= 1 else 0.0
        d2 = d[k - 2] if k >= 2 else 0.0
        u = self.A[0] * d[k] + self.A[1] * (d[k] - d1) * fs + self.A[2] * (d[k] - 2 * d1 + d2) * fs * fs
        self.zu = self.Ad @ self.zu + self.Bd * u
        self.history.append(self.A.copy())
        return u
