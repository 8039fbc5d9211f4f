"""Fitting nominal models (model-spec 5.1): all-pole ``G0 = b0 / (s^n + ... + a0)`` of each order
by output-error least squares in the time domain (ZOH-discretised candidates simulated on the
sampled input, Levenberg-Marquardt on log-coefficients), started from and checked against a
frequency-response estimate."""

from dataclasses import dataclass, field

import numpy as np
from scipy import signal as sps
from scipy.optimize import least_squares

from ..measured.frf import fit_pct, frequency_response
from ..nominal import inverse_coefficients


def simulate_model(num, den, u, fs):
    """Response of G = num/den to the sampled input ``u``, discretised with ZOH at ``fs``."""
    nd, dd, _ = sps.cont2discrete((np.atleast_1d(num), np.asarray(den)), 1.0 / fs, method="zoh")
    return sps.lfilter(np.ravel(nd), dd, u)


def fit_frf_allpole(f, H, order, band):
    """All-pole fit to a frequency response: 1/H(jw) = sum_j c_j (jw)^j by weighted linear LS.

    The weight |H| makes the residual relative in H. Returns (num, den) or None when fewer
    than order + 1 frequencies lie in the band.
    """
    sel = (f >= band[0]) & (f <= band[1]) & np.isfinite(H) & (np.abs(H) > 0)
    if sel.sum() < order + 1:
        return None
    s = 2j * np.pi * f[sel]
    G = H[sel]
    A = np.stack([s**j for j in range(order + 1)], axis=1) * np.abs(G)[:, None]
    b = np.abs(G) / G
    c = np.linalg.lstsq(np.vstack([A.real, A.imag]), np.concatenate([b.real, b.imag]), rcond=None)[0]
    if c[order] == 0:
        return None
    b0 = 1.0 / c[order]
    return [b0], list((c * b0)[::-1])


def frf_error_pct(num, den, f, H, coh, band, fs, min_coherence=0.9):
    """The time-domain fit checked in the frequency domain: the RMS of |G(jw) - H(f)| / |H(f)|
    over the band where the measured response is coherent, in percent.

    G is the ZOH-discretised model at ``fs`` (what the fit assumed), evaluated on the unit circle.
    """
    sel = (f >= band[0]) & (f <= band[1]) & (coh >= min_coherence) & np.isfinite(H) & (np.abs(H) > 0)
    if not np.any(sel):
        return float("nan")
    nd, dd, _ = sps.cont2discrete((np.atleast_1d(num), np.asarray(den)), 1.0 / fs, method="zoh")
    _, G = sps.freqz(np.ravel(nd), dd, worN=2 * np.pi * f[sel] / fs)
    return float(100.0 * np.sqrt(np.mean(np.abs(G - H[sel]) ** 2 / np.abs(H[sel]) ** 2)))


def _stable(den):
    return bool(np.all(np.real(np.roots(den)) < 0)) and np.all(np.asarray(den) > 0)


@dataclass
class ModelFit:
    order: int
    numerator: list
    denominator: list
    fit_pct: float
    rel_std_err: list
    frf_numerator: list | None
    frf_denominator: list | None
    nfev: int
    status: str = "ok"
    message: str = ""
    frf_error_pct: float = float("nan")  # the check against the measured frequency response
    inverse_coefficients: list = field(init=False)

    def __post_init__(self):
        self.inverse_coefficients = (
            list(inverse_coefficients(self.numerator, self.denominator)) if self.numerator else []
        )


def fit_output_error(u, y, fs, order, starts, max_rel_std_err=0.5):
    """Output-error LS fit of an all-pole model of ``order`` from each start; keep the best.

    ``starts`` is a list of (num, den) initial models; unstable starts are skipped. The
    coefficients are fitted as log-multipliers of the start, which keeps them positive.
    """
    best = None
    y_scale = np.max(np.abs(y)) or 1.0
    for num0, den0 in starts:
        if num0 is None or not _stable(den0) or num0[0] <= 0:
            continue
        theta0 = np.concatenate([[num0[0]], np.asarray(den0[1:], float)])

        def residual(p, theta0=theta0):
            th = theta0 * np.exp(p)
            with np.errstate(all="ignore"):
                r = (simulate_model([th[0]], np.r_[1.0, th[1:]], u, fs) - y) / y_scale
            return r if np.all(np.isfinite(r)) else np.full_like(y, 1e3)

        try:
            sol = least_squares(residual, np.zeros(order + 1), method="lm", xtol=1e-12, ftol=1e-12,
                                max_nfev=400 * (order + 1))
        except (ValueError, np.linalg.LinAlgError):
            continue
        if best is None or sol.cost < best[0].cost:
            best = (sol, theta0)
    if best is None:
        return ModelFit(order, [], [], float("nan"), [], None, None, 0, "failed",
                        "no stable starting model (the frequency-response fit and the lower-order models all failed)")
    sol, theta0 = best
    th = theta0 * np.exp(sol.x)
    num, den = [float(th[0])], [1.0, *map(float, th[1:])]
    y_hat = simulate_model(num, den, u, fs)
    dof = max(len(y) - len(th), 1)
    sigma2 = 2.0 * sol.cost / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * sigma2
        rel = np.sqrt(np.clip(np.diag(cov), 0, None))  # d(log theta) = d theta / theta
    except np.linalg.LinAlgError:
        rel = np.full(len(th), np.inf)
    fit = ModelFit(order, num, den, fit_pct(y, y_hat), list(map(float, rel)), None, None, int(sol.nfev))
    if sol.status <= 0:
        fit.status, fit.message = "not_converged", f"least_squares: {sol.message}"
    elif not _stable(den):
        fit.status, fit.message = "unstable", "the fitted model has a pole in the right half-plane"
    elif np.max(rel) > max_rel_std_err:
        worst = int(np.argmax(rel))
        name = "b0" if worst == 0 else f"a{order - worst}"
        fit.status = "ill_determined"
        fit.message = (f"coefficient {name} has a relative standard error of {rel[worst]:.2g} "
                       f"(> {max_rel_std_err:g}): the test does not excite this order's dynamics")
    return fit


def fit_nominal_models(u, y, fs, orders, band, nperseg=8192, max_rel_std_err=0.5, min_residual_gain=0.1):
    """Fit every order in ``orders`` (ascending): FRF start, plus the previous order times a fast pole.

    An order whose output residual is not at least ``min_residual_gain`` (fraction) below the
    next lower order's gets status ``weak``: the test does not determine its extra dynamics
    (a chirp that stays below them, or a plant of lower order). Weak models stay usable.
    """
    f, H, coh = frequency_response(u, y, fs, nperseg)
    fits = {}
    for order in range(1, max(orders) + 1):
        frf = fit_frf_allpole(f, H, order, band)
        starts = [frf] if frf is not None else []
        lower = fits.get(order - 1)
        if lower is not None and lower.numerator:
            for p in (300.0, 1000.0, 3000.0, 10000.0):  # extra pole p/(s + p) [rad/s]
                starts.append(([lower.numerator[0] * p], list(np.polymul(lower.denominator, [1.0, p]))))
        if order == 1 and not starts:
            starts.append(([1.0 / 0.02], [1.0, 1.0 / 0.02]))
        fit = fit_output_error(u, y, fs, order, starts, max_rel_std_err)
        if frf is not None:
            fit.frf_numerator, fit.frf_denominator = list(map(float, frf[0])), list(map(float, frf[1]))
        if fit.numerator:
            fit.frf_error_pct = frf_error_pct(fit.numerator, fit.denominator, f, H, coh, band, fs)
        lower = fits.get(order - 1)
        if fit.status == "ok" and lower is not None and lower.numerator:
            gain = 1.0 - (100.0 - fit.fit_pct) / (100.0 - lower.fit_pct)
            if gain < min_residual_gain:
                fit.status = "weak"
                fit.message = (f"residual only {100 * gain:.1f} % below order {order - 1}'s: this test does "
                               f"not determine the extra dynamics of order {order}")
        fits[order] = fit
    return [fits[o] for o in orders], (f, H, coh)
