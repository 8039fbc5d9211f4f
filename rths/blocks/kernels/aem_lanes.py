"""The additive-error controllers' step (``aem_ac``, ``proposed``; model-spec 3.3-3.4) for a block
of :data:`LANE_BLOCK` lanes of an ensemble at once.

Every array is lane-innermost: lane j of field value ``v[...]`` at ``v[..., j]``, the histories
tick-major (``dc[k, j]``). Each operation then runs over the block's lanes in one short loop of
constant length, which LLVM vectorises; lane after lane, each lane is one chain of dependent
operations (measured: 86-92 ns a lane and tick against 43, scripts/lanes_layout_probe.py).

Per lane the arithmetic is :func:`rths.blocks.builtin.controllers._aem_step`'s, operation for
operation and in its order, so the numbers are the same bits:

* a sum over the taps that exist at tick k (``i * L <= k``, ``j <= k``) adds every tap and keeps
  the sum where the tap does not exist (a select, not a branch);
* what a lane stores is selected by ``alive`` (and, for the Kalman update, by the lane's
  regressor mode): a lane that is not alive keeps its state and histories, only the scratch
  arrays (``h``, ``Ph``, ``z_next``, ``work``) change;
* divisions by numpy's error model (no zero-division check, which would be a branch): the
  divisor ``h' P h + R`` is positive for the lanes that store (R > 0 by validation).
"""

import functools

from . import LANE_BLOCK, njit

# rows of the work array (WORK_ROWS, LANE_BLOCK): one value per lane each
_DFF, _DE, _R, _DA, _DFB, _DC, _S, _INNOV, _GAIN, _INV_S, _GO = range(11)
WORK_ROWS = 11
CAUSAL, AHEAD = 1, 0  # rths.controllers.REGRESSOR_CAUSAL, REGRESSOR_AHEAD (tested equal)


@njit(cache=True, inline="always", error_model="numpy")
def _taps(w, L, seq, k, T, row):
    """T[row, j] = sum_i w[i, j] seq[k - i L_j, j] over the taps with i L_j <= k
    (:func:`rths.blocks.kernels.inverse_model.im_apply` of each lane)."""
    for j in range(LANE_BLOCK):
        T[row, j] = 0.0
    for i in range(w.shape[0]):
        for j in range(LANE_BLOCK):
            at = k - i * L[j]
            acc = T[row, j] + w[i, j] * seq[max(at, 0), j]
            T[row, j] = acc if at >= 0 else T[row, j]


@njit(cache=True, inline="always", error_model="numpy")
def _kalman(xhat, P, h, Ph, R, dc, first, T):
    """The regressor h = [dc_first, dc_first-1, ...] and :func:`rths.blocks.kernels.kalman.kf_update`
    with measurement T[_DE] for the lanes where T[_GO] is 1 (the others keep xhat and P)."""
    q = xhat.shape[0]
    for i in range(q):
        at = first - i
        for j in range(LANE_BLOCK):
            v = dc[max(at, 0), j]
            h[i, j] = v if at >= 0 else 0.0
    for j in range(LANE_BLOCK):
        T[_S, j] = R[j]
        T[_INNOV, j] = T[_DE, j]
    for i in range(q):
        for j in range(LANE_BLOCK):
            Ph[i, j] = 0.0
        for c in range(q):
            for j in range(LANE_BLOCK):
                Ph[i, j] += P[i, c, j] * h[c, j]
        for j in range(LANE_BLOCK):
            T[_S, j] += h[i, j] * Ph[i, j]
            T[_INNOV, j] -= h[i, j] * xhat[i, j]
    for j in range(LANE_BLOCK):
        T[_GAIN, j] = T[_INNOV, j] / T[_S, j]
        T[_INV_S, j] = 1.0 / T[_S, j]
    for i in range(q):
        for j in range(LANE_BLOCK):
            new = xhat[i, j] + Ph[i, j] * T[_GAIN, j]
            xhat[i, j] = new if T[_GO, j] != 0.0 else xhat[i, j]
    for i in range(q):
        for c in range(q):
            for j in range(LANE_BLOCK):
                new = P[i, c, j] - Ph[i, j] * T[_INV_S, j] * Ph[c, j]
                P[i, c, j] = new if T[_GO, j] != 0.0 else P[i, c, j]


@njit(cache=True, inline="always", error_model="numpy")
def _regressor_lanes(alive, regressor, mode, T):
    """T[_GO, j] = 1 for the alive lanes whose regressor is ``mode``; whether there is one."""
    any_lane = False
    for j in range(LANE_BLOCK):
        go = alive[j] and regressor[j] == mode
        T[_GO, j] = 1.0 if go else 0.0
        any_lane = any_lane or go
    return any_lane


@njit(cache=True, _nrt=False, error_model="numpy")  # as the ensemble loop: it allocates nothing
def aem_tick_lanes(k, d, dm, alive, dc_out, w, L, R, regressor, pi, kp, ki, istep, An, Bn, Cn, z, z_next, xhat, P,
                   h, Ph, S, dc, dff, r, da, dfb, xhat_hist, T):
    """Tick k of the additive-error controller for every lane of a block, in place.

    Parameters (lane-innermost, :data:`LANE_BLOCK` lanes; see :class:`rths.blocks.builtin.controllers.AemState`)
    ----------
    k : the tick.
    d : (N, B) desired displacements, rows up to k written; dm : (B,) d^m_k.
    alive : (B,) bool, the lanes that run; dc_out : (B,) written: each lane's command d^c_k.
    w : (n+1, B) inverse-model weights; L, regressor, pi : (B,) int64; R, kp, ki, istep : (B,).
    An (n, n, B), Bn, Cn, z, z_next (n, B): the nominal simulator; xhat, h, Ph (q, B), P (q, q, B),
    S (1, B): the Kalman filter and the PI integral.
    dc, dff, r, da, dfb : (N, B) histories; xhat_hist : (N, q, B); T : (WORK_ROWS, B) work.
    """
    B = LANE_BLOCK
    q, n = xhat.shape[0], z.shape[0]
    # feedforward: the inverse nominal model of d (eqs. 18, 26)
    _taps(w, L, d, k, T, _DFF)
    for j in range(B):
        dff[k, j] = T[_DFF, j] if alive[j] else dff[k, j]
    # additive error d^e = d^m - G0 d^c (eq. 2), from the nominal simulator
    for j in range(B):
        T[_DE, j] = 0.0
    for i in range(n):
        for j in range(B):
            T[_DE, j] += Cn[i, j] * z[i, j]
    for j in range(B):
        T[_DE, j] = dm[j] - T[_DE, j]
    if _regressor_lanes(alive, regressor, CAUSAL, T):
        _kalman(xhat, P, h, Ph, R, dc, k - 1, T)
    # adaptive term: r = -G0^-1 G0^-1 d, d^a_k = sum_j xhat_j r_{k-j+1} (eqs. 14, 20)
    _taps(w, L, dff, k, T, _R)
    for j in range(B):
        r[k, j] = -T[_R, j] if alive[j] else r[k, j]
        T[_DA, j] = 0.0
    for i in range(q):
        at = k - i
        for j in range(B):
            acc = T[_DA, j] + xhat[i, j] * r[max(at, 0), j]
            T[_DA, j] = acc if at >= 0 else T[_DA, j]
    for j in range(B):
        da[k, j] = T[_DA, j] if alive[j] else da[k, j]
        # PI on xi = d - d^m, added to the command (eq. 15): the proposed method's lanes
        xi = d[k, j] - dm[j]
        s_new = S[0, j] + xi * istep[j]
        on = pi[j] == 1
        S[0, j] = s_new if on and alive[j] else S[0, j]
        T[_DFB, j] = kp[j] * xi + ki[j] * s_new if on else 0.0
        dfb[k, j] = T[_DFB, j] if alive[j] else dfb[k, j]
        T[_DC, j] = T[_DFF, j] + T[_DA, j] + T[_DFB, j]
        dc[k, j] = T[_DC, j] if alive[j] else dc[k, j]
        dc_out[j] = T[_DC, j]
    # the nominal simulator's step z_k+1 = A z_k + B d^c_k
    for i in range(n):
        for j in range(B):
            z_next[i, j] = Bn[i, j] * T[_DC, j]
        for c in range(n):
            for j in range(B):
                z_next[i, j] += An[i, c, j] * z[c, j]
    for i in range(n):
        for j in range(B):
            z[i, j] = z_next[i, j] if alive[j] else z[i, j]
    if _regressor_lanes(alive, regressor, AHEAD, T):
        # the paper's eq. 19: H_k = [dc_k .. dc_k-q+1]; xhat used from k+1 on
        _kalman(xhat, P, h, Ph, R, dc, k, T)
    for i in range(q):
        for j in range(B):
            xhat_hist[k, i, j] = xhat[i, j] if alive[j] else xhat_hist[k, i, j]


# ---- the same step, generated for the sizes of a chunk: vectorised across the lanes ----------
#
# One loop over the block's lanes whose body is a lane's whole step as straight-line code (every
# loop over the taps, q and n unrolled into it) on ONE flat array W (row r of lane j at
# W[r * LANE_BLOCK + j]): the constants, the state, a window of the past rows the step reads, the
# tick's inputs and outputs. LLVM's loop vectoriser takes that loop whole (numba runs no SLP
# vectoriser, so the 8-long loops above stay scalar). A store to a second array inside the lane
# loop, a load from one, or a select that reads the memory it stores to kept it scalar
# (measured; scripts/lanes_layout_probe.py): the window is copied in before the loop, the outputs
# into the histories after it, and the state is selected from values already loaded.

_CONSTS = ("w", "An", "Bn", "Cn", "R", "kp", "ki", "istep", "pi")
_STATE = ("z", "xhat", "P", "S")
_OUTPUTS = ("dc", "dff", "r", "da", "dfb")


def work_layout(q: int, n: int, taps: int, causal: bool):
    """{name: first row} of W for the generated step, and its number of rows."""
    back = q if causal else q - 1  # past commands the regressor reads
    sizes = [("w", taps), ("An", n * n), ("Bn", n), ("Cn", n), ("R", 1), ("kp", 1), ("ki", 1), ("istep", 1),
             ("pi", 1), ("z", n), ("xhat", q), ("P", q * q), ("S", 1), ("on", 1), ("dm", 1), ("d", 1)]
    sizes += [(f"d{i}", 1) for i in range(1, taps)] + [(f"dff{i}", 1) for i in range(1, taps)]
    sizes += [(f"dc{i}", 1) for i in range(1, back + 1)] + [(f"r{i}", 1) for i in range(1, q)]
    sizes += [(f"out_{name}", 1) for name in _OUTPUTS]
    rows, at = {}, 0
    for name, size in sizes:
        rows[name], at = at, at + size
    return rows, at


def _field_rows(name, q, n, taps):
    """(field, the W rows it fills, how to index it) for the constants and the state."""
    return {"w": ("im_w", taps, "1"), "An": ("An", n * n, "2"), "Bn": ("Bn", n, "1"), "Cn": ("Cn", n, "1"),
            "R": ("R", 1, "0"), "kp": ("kp", 1, "0"), "ki": ("ki", 1, "0"), "istep": ("integral_step", 1, "0"),
            "pi": ("pi", 1, "0"), "z": ("z", n, "1"), "xhat": ("xhat", q, "1"), "P": ("P", q * q, "2"),
            "S": ("S", 1, "1")}[name]


FIELDS = ("im_w", "L", "q", "R", "regressor", "pi", "kp", "ki", "integral_step", "An", "Bn", "Cn", "z", "z_next",
          "xhat", "P", "h", "Ph", "S", "dc", "dff", "r", "da", "dfb", "xhat_hist", "work")
"""AemState's fields, in order: the generated functions take them as arguments (tested equal)."""


def _params(lines, lead=()):
    """The parameters of a generated function: ``lead``, then the fields its body names (in
    FIELDS order; ``work_flat``, the flat view of ``work``, as W), as the lane loop passes
    them (:func:`rths.blocks.compose.variant_arguments`)."""
    import re

    text = "\n".join(lines)
    used = [f for f in FIELDS if f != "work" and re.search(rf"\b{f}\b", text)]
    return ", ".join([*lead, *used, "work_flat"])


def step_source(q: int, n: int, taps: int, causal: bool, ring: bool = False) -> str:
    """The source of a module with ``start``, ``step`` and ``finish`` for these sizes (q
    parameters, a nominal model of order n, taps inverse-model weights) and regressor mode, for
    every lane of a block sharing the tap spacing L: ``start`` copies the constants and the
    state into W, ``step(k, d, dm, f, alive, dc_out, ...)`` is tick k (as :func:`aem_tick_lanes`,
    the same bits), ``finish`` copies the state back; each takes the fields it uses.

    ``ring``: every lane's L is 1. Then the past values the step reads (d, the feedforward, the
    commands and r of the ticks before) stay in W from tick to tick, shifted by one at the end of
    each, rather than copied in from the histories before every tick (the same values: what the
    histories hold is what W held)."""
    rows, n_rows = work_layout(q, n, taps, causal)
    B = LANE_BLOCK
    out = [f'"""Generated by rths.blocks.kernels.aem_lanes.step_source: q={q}, n={n}, taps={taps}, '
           f'regressor {"causal" if causal else "ahead"}. Do not edit."""',
           "from rths.blocks.kernels import njit", "", "ROWS = " + str(n_rows), ""]

    def index(field, kind, i):  # field's element i (flattened) of lane j
        if kind == "0":
            return f"{field}[j]"
        if kind == "1":
            return f"{field}[{i}, j]"
        return f"{field}[{i // (q if field == 'P' else n)}, {i % (q if field == 'P' else n)}, j]"

    def copies(names, to_w):
        lines = []
        for name in names:
            field, size, kind = _field_rows(name, q, n, taps)
            for i in range(size):
                w = f"W[{(rows[name] + i) * B} + j]"
                value = index(field, kind, i)
                if name == "pi":
                    value = f"1.0 if {value} == 1 else 0.0"
                lines.append(f"        {w} = {value}" if to_w else f"        {value} = {w}")
        return lines

    for fname, names, to_w in (("start", _CONSTS + _STATE, True), ("finish", _STATE, False)):
        body = ["    W = work_flat", f"    for j in range({B}):", *copies(names, to_w)]
        out += ['@njit(cache=True, _nrt=False, error_model="numpy")', f"def {fname}({_params(body)}):", *body, "", ""]

    def w(name, i=0):
        return f"W[{(rows[name] + i) * B} + j]"

    back = q if causal else q - 1
    body = ["    W = work_flat", *([] if ring else ["    Lu = L[0]"]), f"    for j in range({B}):",
            f"        {w('on')} = 1.0 if alive[j] else 0.0", f"        {w('dm')} = dm[j]",
            f"        {w('d')} = d[k, j]"]
    for i in range(1, taps):  # the window: the past rows the step reads
        if ring:
            body += [f"    ok_t{i} = k - {i} >= 0"]
            continue
        body += [f"    at = k - {i} * Lu", f"    ok_t{i} = at >= 0", "    at = max(at, 0)", f"    for j in range({B}):",
                 f"        {w(f'd{i}')} = d[at, j]", f"        {w(f'dff{i}')} = dff[at, j]"]
    for i in range(1, max(back, q - 1) + 1):
        body += [f"    ok_b{i} = k - {i} >= 0"]
        if ring:
            continue
        body += [f"    at = max(k - {i}, 0)", f"    for j in range({B}):"]
        if i <= back:
            body.append(f"        {w(f'dc{i}')} = dc[at, j]")
        if i < q:
            body.append(f"        {w(f'r{i}')} = r[at, j]")
    lane: list[str] = []
    a = lane.append

    def taps_of(acc, first, past):  # acc = sum_i w_i seq_k-iL over the taps that exist (tap 0 always does)
        a(f"{acc} = 0.0")
        a(f"{acc} = {acc} + {w('w')} * {first}")
        for i in range(1, taps):
            a(f"t = {acc} + {w('w', i)} * {w(past + str(i))}")
            a(f"{acc} = t if ok_t{i} else {acc}")

    def kalman(regressor):  # kf_update, h_i = regressor(i)
        for i in range(q):
            a(f"h{i} = {regressor(i)}")
        a(f"s = {w('R')}")
        a("inn = de")
        for i in range(q):
            a("acc = 0.0")
            for c in range(q):
                a(f"acc += p{i}_{c} * h{c}")
            a(f"ph{i} = acc")
            a(f"s += h{i} * acc")
            a(f"inn -= h{i} * x{i}")
        a("g = inn / s")
        for i in range(q):
            a(f"x{i} += ph{i} * g")
        a("inv_s = 1.0 / s")
        for i in range(q):
            a(f"ki_ = ph{i} * inv_s")
            for c in range(q):
                a(f"p{i}_{c} -= ki_ * ph{c}")

    a(f"on = {w('on')} != 0.0")
    for i in range(n):
        a(f"z{i} = {w('z', i)}")
    for i in range(q):
        a(f"x{i} = x{i}_0 = {w('xhat', i)}")
        for c in range(q):
            a(f"p{i}_{c} = p{i}_{c}_0 = {w('P', i * q + c)}")
    a(f"s_0 = {w('S')}")
    taps_of("ff", w("d"), "d")  # feedforward: the inverse nominal model of d
    a("y = 0.0")
    for i in range(n):
        a(f"y += {w('Cn', i)} * z{i}")
    a(f"de = {w('dm')} - y")
    if causal:
        kalman(lambda i: f"{w(f'dc{i + 1}')} if ok_b{i + 1} else 0.0")
    taps_of("rr", "ff", "dff")
    a("rk = -rr")
    a("ad = 0.0")
    a("ad += x0 * rk")
    for i in range(1, q):
        a(f"t = ad + x{i} * {w(f'r{i}')}")
        a(f"ad = t if ok_b{i} else ad")
    a(f"xi = {w('d')} - {w('dm')}")
    a(f"s_new = s_0 + xi * {w('istep')}")
    a(f"pon = {w('pi')} != 0.0")
    a(f"{w('S')} = s_new if pon and on else s_0")
    a(f"fb = {w('kp')} * xi + {w('ki')} * s_new if pon else 0.0")
    a("c_ = ff + ad + fb")
    for name, value in zip(_OUTPUTS, ("c_", "ff", "rk", "ad", "fb")):
        a(f"{w('out_' + name)} = {value}")
    for i in range(n):
        a(f"zn{i} = {w('Bn', i)} * c_")
        for c in range(n):
            a(f"zn{i} += {w('An', i * n + c)} * z{c}")
    for i in range(n):
        a(f"{w('z', i)} = zn{i} if on else z{i}")
    if not causal:
        kalman(lambda i: "c_" if i == 0 else f"{w(f'dc{i}')} if ok_b{i} else 0.0")
    for i in range(q):
        a(f"{w('xhat', i)} = x{i} if on else x{i}_0")
        for c in range(q):
            a(f"{w('P', i * q + c)} = p{i}_{c} if on else p{i}_{c}_0")
    if ring:  # the window of the next tick: shifted by one, this tick's values first
        shifts = (("d", taps - 1, w("d")), ("dff", taps - 1, "ff"), ("dc", back, "c_"), ("r", q - 1, "rk"))
        for past, size, now in shifts:
            for i in range(size, 1, -1):
                a(f"{w(past + str(i))} = {w(past + str(i - 1))}")
            if size >= 1:
                a(f"{w(past + '1')} = {now}")
    body += [f"    for j in range({B}):", *["        " + line for line in lane]]
    body += [f"    for j in range({B}):", f"        dc_out[j] = {w('out_dc')}", "        if alive[j]:"]
    body += [f"            {name}[k, j] = {w('out_' + name)}" for name in _OUTPUTS]
    body += [f"            xhat_hist[k, {i}, j] = {w('xhat', i)}" for i in range(q)]
    out += ['@njit(cache=True, _nrt=False, error_model="numpy")',
            f"def step({_params(body, ('k', 'd', 'dm', 'f', 'alive', 'dc_out'))}):", *body, ""]
    return "\n".join(out)


@functools.cache
def generated_step(q: int, n: int, taps: int, causal: bool, ring: bool = False):
    """(module name, path) of :func:`step_source`'s module for these sizes, written once into
    the kernel cache folder (whose name holds a digest of this file: never stale)."""
    from . import write_generated

    name = f"rths_aem_lanes_q{q}_n{n}_t{taps}_{'causal' if causal else 'ahead'}{'_ring' if ring else ''}"
    return name, str(write_generated(name, step_source(q, n, taps, causal, ring)))
