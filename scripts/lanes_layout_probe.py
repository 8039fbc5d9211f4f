"""Probe of data layouts for the ensembles: the additive-error controller's step (inverse model,
nominal simulator, Kalman update, adaptive term, PI) for 8 lanes, written three ways over the same
inputs:

* ``per_lane``: lane after lane, every array lane-first ``x[m, ...]``, rths's own ``kf_update``
  (the form of the lane loop before the controllers stepped their lanes at once);
* ``lane_innermost``: every array lane-innermost (``x[..., m]``, 8 lanes a row) and the
  histories tick-major, each operation over the 8 lanes (the form of
  ``rths.blocks.kernels.aem_lanes.aem_tick_lanes``, which the ensembles run otherwise);
* rths's own step generated for the sizes (``aem_lanes.step_source``): the whole step as
  straight-line code in one loop over the 8 lanes on one flat array, which the ensembles run
  where a chunk's lanes share the tap spacing and the regressor mode.

All three must give the same bits (checked); the script prints ns per lane and tick of each.
It measures layouts, not rths's kernels themselves: no plant, a synthetic d^m.

    python scripts/lanes_layout_probe.py [--repeats 5]
"""

import argparse
import time
from pathlib import Path

import numpy as np
from numba import njit

from rths.blocks.kernels.kalman import kf_update


@njit(cache=False)
def per_lane(N, M, d, dmeas, w, An, Bn, Cn, z, zn, xhat, P, h, Ph, S, R, kp, ki, dc, dff, r, da, dfb, xh):
    q = xhat.shape[1]
    n = z.shape[1]
    nw = w.shape[1]
    for k in range(N):
        for m in range(M):
            acc = 0.0
            for i in range(min(nw, k + 1)):
                acc += w[m, i] * d[m, k - i]
            dff[m, k] = acc
            y = 0.0
            for i in range(n):
                y += Cn[m, i] * z[m, i]
            de = dmeas[m, k] - y
            acc2 = 0.0
            for i in range(min(nw, k + 1)):
                acc2 += w[m, i] * dff[m, k - i]
            r[m, k] = -acc2
            a = 0.0
            for j in range(min(q, k + 1)):
                a += xhat[m, j] * r[m, k - j]
            da[m, k] = a
            xi = d[m, k] - dmeas[m, k]
            S[m] += xi * (1.0 / 1024.0)
            fb = kp[m] * xi + ki[m] * S[m]
            dfb[m, k] = fb
            c = acc + a + fb
            dc[m, k] = c
            for i in range(n):
                t = Bn[m, i] * c
                for j in range(n):
                    t += An[m, i, j] * z[m, j]
                zn[m, i] = t
            for i in range(n):
                z[m, i] = zn[m, i]
            for j in range(q):
                i = k - j
                h[m, j] = dc[m, i] if i >= 0 else 0.0
            kf_update(xhat[m], P[m], h[m], de, R[m], Ph[m])
            for j in range(q):
                xh[m, k, j] = xhat[m, j]

@njit(cache=False, inline="always")
def _taps(w, seq, k, out):
    """out[k] = sum_i w[i] seq[k - i] for 8 lanes at once (the inverse model's taps)."""
    for m in range(8):
        out[k, m] = 0.0
    for i in range(min(w.shape[0], k + 1)):
        for m in range(8):
            out[k, m] += w[i, m] * seq[k - i, m]


@njit(cache=False, error_model="numpy")
def lane_innermost(N, d, dmeas, w, An, Bn, Cn, z, zn, xhat, P, h, Ph, S, R, kp, ki, dc, dff, r, da, dfb, xh):
    # every array lane-innermost: (..., 8); the histories tick-major (N, 8)
    q = xhat.shape[0]
    n = z.shape[0]
    s = np.empty(8)
    innov = np.empty(8)
    y = np.empty(8)
    c = np.empty(8)
    for k in range(N):
        _taps(w, d, k, dff)
        for m in range(8):
            y[m] = 0.0
        for i in range(n):
            for m in range(8):
                y[m] += Cn[i, m] * z[i, m]
        _taps(w, dff, k, r)
        for m in range(8):
            r[k, m] = -r[k, m]
            da[k, m] = 0.0
        for j in range(min(q, k + 1)):
            for m in range(8):
                da[k, m] += xhat[j, m] * r[k - j, m]
        for m in range(8):
            xi = d[k, m] - dmeas[k, m]
            S[m] += xi * (1.0 / 1024.0)
            dfb[k, m] = kp[m] * xi + ki[m] * S[m]
            c[m] = dff[k, m] + da[k, m] + dfb[k, m]
            dc[k, m] = c[m]
        for i in range(n):
            for m in range(8):
                zn[i, m] = Bn[i, m] * c[m]
            for j in range(n):
                for m in range(8):
                    zn[i, m] += An[i, j, m] * z[j, m]
        for i in range(n):
            for m in range(8):
                z[i, m] = zn[i, m]
        for j in range(q):
            for m in range(8):
                h[j, m] = dc[k - j, m] if k - j >= 0 else 0.0
        for m in range(8):
            s[m] = R[m]
            innov[m] = dmeas[k, m] - y[m]
        for i in range(q):
            for m in range(8):
                Ph[i, m] = 0.0
            for j in range(q):
                for m in range(8):
                    Ph[i, m] += P[i, j, m] * h[j, m]
            for m in range(8):
                s[m] += h[i, m] * Ph[i, m]
                innov[m] -= h[i, m] * xhat[i, m]
        for i in range(q):
            for m in range(8):
                xhat[i, m] += Ph[i, m] * (innov[m] / s[m])
        for i in range(q):
            for j in range(q):
                for m in range(8):
                    P[i, j, m] -= Ph[i, m] * (1.0 / s[m]) * Ph[j, m]
        for j in range(q):
            for m in range(8):
                xh[k, j, m] = xhat[j, m]

FIELDS = ("im_w", "L", "q", "R", "regressor", "pi", "kp", "ki", "integral_step", "An", "Bn", "Cn", "z", "z_next",
          "xhat", "P", "h", "Ph", "S", "dc", "dff", "r", "da", "dfb", "xhat_hist", "work")
"""The AemState fields the driver takes, in this order (the generated step names those it uses)."""


def _generated(q, n, nw):
    """rths's own step generated for these sizes (``aem_lanes.step_source``, regressor ahead) and
    a driver that runs it over every tick: ``drive(N, d, dmeas, dm_tick, alive, dc_out, *fields)``,
    calling ``start``, ``step`` and ``finish`` with the fields each names, as the lane loop does
    (:func:`rths.blocks.compose.variant_arguments`)."""
    import importlib.util
    import tempfile

    from rths.blocks.compose import variant_arguments
    from rths.blocks.kernels.aem_lanes import generated_step

    name, path = generated_step(q, n, nw, False)
    calls = variant_arguments((name, path), FIELDS)  # the loop's names: c_FIELD, c_FIELD_flat
    flat = sorted({a for names in calls.values() for a in names if a.endswith("_flat")})
    args = ", ".join(f"c_{f}" for f in FIELDS)
    src = "\n".join([
        "from numba import njit", "from rths.blocks.loader import load_block_module",
        f"_kc = load_block_module({path!r}, {name!r})", "",
        "@njit(cache=False, _nrt=False)",
        f"def drive(N, d, dmeas, dm_tick, alive, dc_out, {args}):",
        *[f"    {a} = {a[:-5]}.reshape({a[:-5]}.size)" for a in flat],
        f"    _kc.start({', '.join(calls['start'])})",
        "    for k in range(N):",
        "        for j in range(8):",
        "            dm_tick[j] = dmeas[k, j]",
        f"        _kc.step(k, d, dm_tick, dm_tick, alive, dc_out, {', '.join(calls['step'])})",
        f"    _kc.finish({', '.join(calls['finish'])})", ""])
    folder = Path(tempfile.mkdtemp(prefix="rths-probe-"))
    (folder / "probe_drive.py").write_text(src)
    spec = importlib.util.spec_from_file_location("probe_drive", folder / "probe_drive.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.drive


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="timings of each (default 5; the first compiles)")
    args = ap.parse_args()
    N, M, q, n, nw = 20480, 8, 4, 2, 3
    rng = np.random.default_rng(1)
    d = np.ascontiguousarray(0.005 * np.sin(np.arange(N)[None, :] * 2 * np.pi * 2 / 1024 + rng.uniform(0, 1, (M, 1))))
    dmeas = np.ascontiguousarray(np.roll(d, 10, axis=1) * 0.98)
    w = rng.normal(size=(M, nw))
    An = np.tile(np.array([[0.9, -0.1], [0.01, 1.0]]), (M, 1, 1))
    Bn = np.tile([0.01, 0.0], (M, 1))
    Cn = np.tile([0.0, 1.0], (M, 1))

    def fresh_aos():
        return {"z": np.zeros((M, n)), "zn": np.zeros((M, n)), "xhat": np.zeros((M, q)),
                "P": np.tile(np.eye(q), (M, 1, 1)), "h": np.zeros((M, q)), "Ph": np.zeros((M, q)), "S": np.zeros(M),
                "R": np.full(M, 1e-4), "kp": np.full(M, 2.0), "ki": np.full(M, 1.0), "dc": np.zeros((M, N)),
                "dff": np.zeros((M, N)), "r": np.zeros((M, N)), "da": np.zeros((M, N)), "dfb": np.zeros((M, N)),
                "xh": np.zeros((M, N, q))}

    def to_soa(a):
        out = {}
        for k, v in a.items():
            if v.ndim == 1:
                out[k] = v.copy()
            elif k in ("dc", "dff", "r", "da", "dfb"):
                out[k] = np.ascontiguousarray(v.T)
            elif k == "xh":
                out[k] = np.ascontiguousarray(np.transpose(v, (1, 2, 0)))
            else:
                out[k] = np.ascontiguousarray(np.moveaxis(v, 0, -1))
        return out

    from rths.blocks.kernels.aem_lanes import work_layout

    generated = _generated(q, n, nw)
    for _ in range(args.repeats):
        A = fresh_aos()
        t0 = time.perf_counter()
        per_lane(N, M, d, dmeas, w, An, Bn, Cn, A["z"], A["zn"], A["xhat"], A["P"], A["h"], A["Ph"], A["S"], A["R"],
                 A["kp"], A["ki"], A["dc"], A["dff"], A["r"], A["da"], A["dfb"], A["xh"])
        ta = time.perf_counter() - t0
        B = to_soa(fresh_aos())
        dT, dmT = np.ascontiguousarray(d.T), np.ascontiguousarray(dmeas.T)
        wT, AnT = np.ascontiguousarray(w.T), np.ascontiguousarray(np.moveaxis(An, 0, -1))
        BnT, CnT = np.ascontiguousarray(Bn.T), np.ascontiguousarray(Cn.T)
        t0 = time.perf_counter()
        lane_innermost(N, dT, dmT, wT, AnT, BnT, CnT, B["z"], B["zn"], B["xhat"], B["P"], B["h"], B["Ph"], B["S"],
                       B["R"], B["kp"], B["ki"], B["dc"], B["dff"], B["r"], B["da"], B["dfb"], B["xh"])
        tb = time.perf_counter() - t0
        same = np.array_equal(A["dc"], B["dc"].T) and np.array_equal(A["xh"], np.transpose(B["xh"], (2, 0, 1)))
        C = to_soa(fresh_aos())  # the AemState fields, stacked lane-innermost as an ensemble stacks them
        lanes = np.ones(M, np.int64)
        fields = (wT, lanes, lanes * q, C["R"], lanes * 0, lanes, C["kp"], C["ki"], np.full(M, 1.0 / 1024.0), AnT, BnT,
                  CnT, C["z"], C["zn"], C["xhat"], C["P"], C["h"], C["Ph"], C["S"].reshape(1, M), C["dc"], C["dff"],
                  C["r"], C["da"], C["dfb"], C["xh"], np.zeros((work_layout(q, n, nw, True)[1], M)))
        t0 = time.perf_counter()
        generated(N, dT, dmT, np.zeros(M), np.ones(M, np.bool_), np.zeros(M), *fields)
        tc = time.perf_counter() - t0
        same_c = np.array_equal(A["dc"], C["dc"].T) and np.array_equal(A["xh"], np.transpose(C["xh"], (2, 0, 1)))
        print(f"per lane {1e9 * ta / (N * M):6.1f} ns a lane and tick, lane-innermost {1e9 * tb / (N * M):6.1f} "
              f"(ratio {ta / tb:.2f}, the same bits: {same}), rths's generated step {1e9 * tc / (N * M):6.1f} "
              f"(ratio {ta / tc:.2f}, the same bits: {same_c})")


if __name__ == "__main__":
    main()
