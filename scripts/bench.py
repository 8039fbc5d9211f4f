"""Speed benchmark of the composed closed loop against a plain-C yardstick.

Case: the composed loop (:mod:`rths.blocks.compose`) of the servo-hydraulic plant block and the
``proposed`` controller block (IM order 2 from
paper Table 4, additive-error FIR q = 4 by Kalman filter, PI with K_p = 2, K_I = 1 on the
'dt' integral, 'ahead' regressor, R = 1e-4, P0 = I, x0 = 0) tracking a 60 s, 5 mm,
0.1-10 Hz linear chirp at 1024 Hz with 16 RK4 sub-steps per tick.

Measured in one run:

* numba compile time: a child process with a fresh, empty ``NUMBA_CACHE_DIR`` (cold
  compile of every kernel), and the first call in this process (cache state reported);
* best-of-N kernel time (arrays rebuilt for each repeat, only the kernel call timed),
  interleaved round by round with the C runs below so that both see the same machine load;
* best-of-N time of ``scripts/closed_loop.c`` (same loop and equations, built here with
  gcc -O3 -march=native, and again with the SLP vectoriser off), whose d^m must equal the
  kernel's to 1e-9 m;
* the pure-Python twin: the same kernel code with ``NUMBA_DISABLE_JIT=1`` (child process)
  on the first second of the chirp.

Second case, vRTHS: the composed loop with the shear-frame substructure block, called exactly
as ``rths.vrths.simulate_vrths`` calls it: the paper's 3-story frame (``paper_3story``) as the
numerical substructure, central difference at 1024 Hz, El Centro (the built-in record,
``{builtin: el_centro}``, shipped in ``rths/data/ground_motions/``) scaled to 0.4 g (41.18 s,
42169 ticks), the same ``proposed`` controller and sub-steps, NS bound 1.0 m. Best-of-N
kernel time, interleaved round by round with the vRTHS loop of ``scripts/closed_loop.c``
(same step order; both builds), whose d^m and NS floor-1 history must equal the kernel's to
1e-9 m.

Ensembles: 256 perturbed 20 s runs in ensemble mode against the single-run loop and the C
yardstick (``ensemble_benchmark``), and on the benchmark plant against both
(``ensemble_benchmark_silva2020``); a user's block against the same arithmetic by hand, in an
ensemble against its own single runs, and its cold compile and warm cache load (``plugin_benchmark``).

usage: python scripts/bench.py [--repeats N] [--quick] [--json PATH] [--sweep-only] [--sweep-runs N] [--ensemble-only]
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
BUILD = HERE / "_build"
C_SRC = HERE / "closed_loop.c"
C_EXE = BUILD / "closed_loop"
CFLAGS = ["-O3", "-march=native", "-std=c99", "-ffp-contract=off"]  # no FMA: numba fuses none either
# a second build, reported for information: gcc's SLP vectoriser packs the 6-state RK4 arithmetic
# into ymm vectors, which made this latency-bound loop ~17 % slower when measured (same results)
C_EXE_NOSLP = BUILD / "closed_loop_noslp"
CFLAGS_NOSLP = [*CFLAGS, "-fno-tree-slp-vectorize"]

FS = 1024.0
N_SUB = int(os.environ.get("RTHS_BENCH_NSUB", "2"))  # the converged default (README); RTHS_BENCH_NSUB overrides
DURATION_S = 60.0
TOL_M = 1e-9  # C vs numba, max |dm difference| (and, vRTHS, max |NS floor-1 difference|)

# the vRTHS case
EL_CENTRO = "el_centro"  # a built-in record (rths records)
VR_PGA_G = 0.4
VR_INTEGRATOR = "cdm"
VR_BOUND_M = 1.0


def make_case(n_ticks=None):
    """Desired chirp, controller spec and plant constants of the benchmark case."""
    from rths.controllers import ProposedController
    from rths.plant import PlantParams, plant_consts
    from rths.signals import ChirpSignal

    d = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10.0, amplitude_m=5e-3, duration_s=DURATION_S).generate(FS)
    if n_ticks is not None:
        d = d[:n_ticks]
    spec = ProposedController(type="proposed", nominal={"paper_table4": 2}, spacing=1, q=4, R=1e-4, P0=1.0,
                              regressor="ahead", kp=2.0, ki=1.0, integral="dt")
    plant = PlantParams()
    return np.ascontiguousarray(d), spec, plant, plant_consts(plant)


def run_kernel(d, spec, plant, P):
    """One call of the composed loop (blocks set up first, only the loop call timed);
    returns (seconds, status, k_stop, dm)."""
    from rths.blocks.protocol import Context
    from rths.blocks.run import run_composition
    from rths.simulate import compose

    comp, params = compose(spec, plant)
    r = run_composition(comp, params, Context(FS, len(d), N_SUB), np.array(d), float(plant.stroke_limit), np.inf)
    return r.kernel_s, r.status, r.k_stop, r.dm


def composed_loop_of(spec, plant, substructure=None):
    from rths.blocks.compose import composed_loop
    from rths.simulate import compose

    return composed_loop(compose(spec, plant, (), substructure)[0])


def make_vrths_case():
    """Ground acceleration, frame recursion, controller spec and plant of the vRTHS case."""
    from rths.ground_motions import BuiltinRecordSpec
    from rths.structures import paper_3story
    from rths.vrths import frame_recursion, prepare_ground_motion

    spec_gm = BuiltinRecordSpec(builtin=EL_CENTRO)
    ag, _ = prepare_ground_motion(spec_gm, ".", FS, EL_CENTRO, pga_g=VR_PGA_G)
    ag = np.ascontiguousarray(ag, dtype=np.float64)
    frame = paper_3story()
    rec = frame_recursion(frame, FS, VR_INTEGRATOR, float(ag[0]))
    _, spec, plant, P = make_case(n_ticks=2)  # the same controller spec and plant
    return ag, frame, rec, spec, plant, P


def run_vrths_kernel(ag, rec, spec, plant, P):
    """One call of the composed vRTHS loop as rths.vrths.simulate_vrths makes it (blocks set up
    first, only the loop call timed); returns (seconds, status, k_stop, dm, ns_floors)."""
    from rths.blocks.builtin.substructures import FrameParams, ShearFrameBlock
    from rths.blocks.protocol import Context
    from rths.blocks.run import run_composition
    from rths.simulate import compose

    N = len(ag)
    comp, params = compose(spec, plant, (), (ShearFrameBlock, FrameParams()))
    ctx = Context(FS, N, N_SUB, extra={"recursion": rec, "ag": ag, "bound": VR_BOUND_M})
    r = run_composition(comp, params, ctx, np.zeros(N), float(plant.stroke_limit), np.inf)
    return r.kernel_s, r.status, r.k_stop, r.dm, r.states[-1].floors


# ---- child processes ---------------------------------------------------------------------

def child_cold(dm_path):
    """Cold compile (the parent points NUMBA_CACHE_DIR at an empty folder); d^m saved to ``dm_path``."""
    t0 = time.perf_counter()
    import rths.blocks.builtin  # noqa: F401 - imported to time the cold import and compile
    t_import = time.perf_counter() - t0
    d, spec, plant, P = make_case()
    t_first, *_ = run_kernel(d, spec, plant, P)
    t_second, _, _, dm = run_kernel(d, spec, plant, P)
    np.save(dm_path, dm)
    print(json.dumps({"import_s": t_import, "first_call_s": t_first, "second_call_s": t_second}))


def child_nojit(n_ticks):
    """The kernel code run as plain Python (the parent sets NUMBA_DISABLE_JIT=1)."""
    import numba

    assert numba.config.DISABLE_JIT, "expected NUMBA_DISABLE_JIT=1"
    d, spec, plant, P = make_case(n_ticks)
    t, status, k_stop, dm = run_kernel(d, spec, plant, P)
    print(json.dumps({"seconds": t, "status": status, "k_stop": k_stop, "n_ticks": n_ticks, "dm": dm.tolist()}))


def run_child(args, env_extra):
    env = dict(os.environ, **env_extra)
    out = subprocess.run([sys.executable, __file__, *args], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"child {args} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---- the C yardstick -----------------------------------------------------------------------

def build_c(exe, flags):
    BUILD.mkdir(parents=True, exist_ok=True)
    cmd = ["gcc", *flags, "-o", str(exe), str(C_SRC), "-lm"]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"gcc failed: {' '.join(cmd)}\n{out.stderr}")
    return " ".join(cmd), time.perf_counter() - t0


def c_params(spec, plant, P, n_ticks):
    """The flat float64 parameter vector that closed_loop.c reads (see its header). ``P``: the
    plant's PlantConsts, or for the benchmark's plant its Silva2020Consts (marked -2020)."""
    from rths.controllers import build_controller

    c, a = build_controller(spec, FS, n_ticks)
    n, q = len(a.Cn), c.q
    head = [-2020.0] if type(P).__name__ == "Silva2020Consts" else []
    vals = [*head, *map(float, P), float(plant.stroke_limit),
            c.code, c.L, c.q, c.R, c.regressor, c.kp, c.ki, c.integral_step,
            len(a.im_w), *a.im_w, n, *a.An.ravel(), *a.Bn, *a.Cn, *a.xhat[:q], *a.P[:q, :q].ravel()]
    return np.asarray(vals, dtype=np.float64)


def c_frame_params(rec, bound):
    """The optional frame section of closed_loop.c's parameter file (vRTHS; see its header)."""
    m = len(rec.y0)
    vals = [1.0, m, rec.n_floors, float(bound), *rec.Phi.ravel(), *rec.Psi.ravel(), *rec.ga, *rec.gf, *rec.y0,
            *rec.y_prev0]
    return np.asarray(vals, dtype=np.float64)


def run_c(exe, tmp, repeats):
    """Run the C loop ``repeats`` times on the inputs in ``tmp``; returns (best s, status, k_stop, dm)."""
    cmd = [str(exe), str(tmp / "params.bin"), str(tmp / "d.bin"), repr(FS), str(N_SUB), str(repeats),
           str(tmp / "dm.bin")]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"closed_loop failed:\n{out.stderr}")
    status, k_stop, best = out.stdout.split()
    return float(best), int(status), int(k_stop), np.fromfile(tmp / "dm.bin", dtype=np.float64)


def run_c_vrths(exe, tmp, repeats, n_floors):
    """The C vRTHS loop on ``tmp``/vr_params.bin and vr_ag.bin; returns (best s, status, k_stop, dm, floors)."""
    cmd = [str(exe), str(tmp / "vr_params.bin"), str(tmp / "vr_ag.bin"), repr(FS), str(N_SUB), str(repeats),
           str(tmp / "vr_dm.bin"), str(tmp / "vr_floors.bin")]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"closed_loop (vRTHS) failed:\n{out.stderr}")
    status, k_stop, best = out.stdout.split()
    floors = np.fromfile(tmp / "vr_floors.bin", dtype=np.float64).reshape(-1, n_floors)
    return float(best), int(status), int(k_stop), np.fromfile(tmp / "vr_dm.bin", dtype=np.float64), floors


def max_abs_diff(a, b):
    """max |a - b|; inf when the shapes differ or exactly one side is NaN somewhere."""
    if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
        return float("inf")
    ok = ~np.isnan(a)
    return float(np.max(np.abs(a[ok] - b[ok]))) if ok.any() else 0.0


# ---- main ----------------------------------------------------------------------------------

# ---- sweep benchmark: the runner around the kernels ------------------------------------------

SWEEP_RUNS = 200
SWEEP_YAML = """\
study: sweep_bench
signals:
  chirp: {{type: chirp, f0_hz: 0.1, f1_hz: 10.0, amplitude_m: 0.005, duration_s: {duration}}}
controllers:
  proposed: {{}}
sweep:
  controllers.proposed.kp: {{start: 0.01, stop: {stop}, step: 0.01}}
"""


def sweep_benchmark(runs=SWEEP_RUNS, duration_s=20.0):
    """Runner efficiency and the --jobs 2 speed-up on ``runs`` short runs (one invocation).

    * efficiency, serial: time inside the numba kernels of the runs (closed loop, and the J1 lag
      search) over the wall time of ``run_study``; also the closed loop alone;
    * speed-up of 2 processes over 1, with a pool started for the study (what ``rths run
      --jobs 2`` does, spawn and imports included) and with a pool already started (steady state).
    """
    from rths.run.executors import execute_batch, process_pool
    from rths.run.study import run_study
    from rths.study import load_study

    with tempfile.TemporaryDirectory(prefix="rths-sweep-") as tmp:
        tmp = Path(tmp)
        cfg = tmp / "sweep.yaml"
        cfg.write_text(SWEEP_YAML.format(duration=duration_s, stop=round(0.01 * runs, 2)))
        study = load_study(cfg)
        assert len(study.runs) == runs, len(study.runs)

        def timed(out, **kw):
            t0 = time.perf_counter()
            df = run_study(study, tmp / out, **kw).table
            return time.perf_counter() - t0, df

        timed("warm", jobs=1, executor="serial")  # compile / load the kernels in this process
        wall1, df1 = timed("serial", jobs=1, executor="serial")
        wall2_cold, df2 = timed("jobs2_cold", jobs=2, executor="processes")
        with process_pool(2) as pool:
            # start both workers and load their kernels before the clock starts
            list(pool.map(execute_batch, [study.runs[:1]] * 2, [str(study.base_dir)] * 2, [None] * 2))
            wall2_warm, df3 = timed("jobs2_warm", jobs=2, executor="processes", pool=pool)
        cols = [c for c in df1.columns if c not in ("wall_s", "kernel_s", "indicators_s")]
        identical = df1[cols].equals(df2[cols]) and df1[cols].equals(df3[cols])
    kernel = float(df1["kernel_s"].sum())
    kernels = kernel + float(df1["indicators_s"].sum())
    return {
        "runs": runs, "duration_s": duration_s, "serial_wall_s": wall1, "kernel_s": kernel,
        "kernels_incl_indicators_s": kernels, "efficiency": kernels / wall1, "efficiency_closed_loop": kernel / wall1,
        "jobs2_wall_s": wall2_cold, "speedup_jobs2": wall1 / wall2_cold,
        "jobs2_warm_pool_wall_s": wall2_warm, "speedup_jobs2_warm_pool": wall1 / wall2_warm,
        "tables_identical": bool(identical),
    }


def print_sweep(sw):
    print(f"sweep: {sw['runs']} runs of a {sw['duration_s']:g} s chirp, proposed controller "
          "(runner around the kernels)")
    rows = [
        ("serial wall time", f"{sw['serial_wall_s']:.2f} s",
         f"{1e3 * sw['serial_wall_s'] / sw['runs']:.2f} ms per run"),
        ("efficiency (kernels / wall)", f"{sw['efficiency']:.3f}",
         f"target >= 0.9; kernels = closed loop {sw['kernel_s']:.2f} s + J1 lag search "
         f"{sw['kernels_incl_indicators_s'] - sw['kernel_s']:.2f} s"),
        ("efficiency (closed loop / wall)", f"{sw['efficiency_closed_loop']:.3f}", ""),
        ("--jobs 2 wall time", f"{sw['jobs2_wall_s']:.2f} s", "a pool started for the study (spawn + imports)"),
        ("speed-up --jobs 2 / --jobs 1", f"{sw['speedup_jobs2']:.2f}", "target >= 1.8"),
        ("--jobs 2, pool already started", f"{sw['jobs2_warm_pool_wall_s']:.2f} s",
         f"speed-up {sw['speedup_jobs2_warm_pool']:.2f}"),
        ("tables identical (serial, 2 pools)", str(sw["tables_identical"]), ""),
    ]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    for name, val, note in rows:
        print(f"  {name:<{w0}}  {val:>{w1}}  {note}")


# ---- ensembles: many perturbed runs in lock-step ----------------------------------------------

ENSEMBLE_RUNS = 256
ENSEMBLE_S = 20.0


def _time_ensemble(prepared, spec, plant, c_consts, chunk, repeats):
    """Best-of-``repeats`` wall times of ``prepared`` in ensemble mode (batches of ``chunk``), one
    run at a time, and through the C yardstick (its loop per run, for the first run's plant,
    times the runs), interleaved; and whether every lane's d^m equals its single run's."""
    from rths.blocks.ensemble import run_lanes

    runs = len(prepared)
    run_lanes(prepared[:chunk])  # compile / load
    prepared[0].run()
    gcc_cmd, _ = build_c(C_EXE, CFLAGS)
    t_lanes, t_loops, t_single, t_c = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        c_params(spec, plant, c_consts, len(prepared[0].d)).tofile(tmp / "params.bin")
        np.ascontiguousarray(prepared[0].d).tofile(tmp / "d.bin")
        for _ in range(repeats):
            # chunk after chunk, each chunk's results dropped before the next, as the runner
            # does once it has a chunk's rows (their memory is the next chunk's)
            loops, t0 = 0.0, time.perf_counter()
            for i in range(0, runs, chunk):
                loops += sum(lo.kernel_s for lo in run_lanes(prepared[i:i + chunk]))
            t_lanes.append(time.perf_counter() - t0)
            t_loops.append(loops)  # the lane loops alone (as the C figure)
            t0 = time.perf_counter()
            singles = [pr.run() for pr in prepared]
            t_single.append(time.perf_counter() - t0)
            best, c_status, _, c_dm = run_c(C_EXE, tmp, 3)
            t_c.append(best * runs)
    lanes = [r for i in range(0, runs, chunk) for r in run_lanes(prepared[i:i + chunk])]  # untimed: kept for the check
    identical = all(np.array_equal(pr.finish(lo).dm, si.dm) for pr, lo, si in zip(prepared, lanes, singles))
    lane_s, single_s, c_s, loop_s = min(t_lanes), min(t_single), min(t_c), min(t_loops)
    return {"runs": runs, "ok_runs": sum(si.status == "ok" for si in singles), "identical": identical,
            "ensemble_s": lane_s, "single_s": single_s, "c_s": c_s, "ensemble_loop_s": loop_s,
            "ensemble_loop_runs_per_s": runs / loop_s, "ensemble_loop_vs_c": c_s / loop_s,
            "ensemble_runs_per_s": runs / lane_s, "single_runs_per_s": runs / single_s, "c_runs_per_s": runs / c_s,
            "ensemble_vs_single": single_s / lane_s, "ensemble_vs_c": c_s / lane_s, "c_status": c_status,
            "c_vs_numba_max_abs_dm_m": max_abs_diff(c_dm, singles[0].dm), "gcc": gcc_cmd}


def ensemble_benchmark(runs=ENSEMBLE_RUNS, duration_s=ENSEMBLE_S, chunk=64, repeats=3):
    """Throughput of ``runs`` perturbed runs (the ``proposed`` controller on the servo plant, moving
    mass and damper current drawn per run, a 20 s chirp) in ensemble mode (batches of ``chunk``
    runs, as the runner sends them; ``rths.blocks.ensemble.LANES`` lanes a call) against the
    single-run loop and the single-run C yardstick, per core (one process);
    best of ``repeats`` each, interleaved. Every lane's d^m must equal its single run's."""
    from rths.blocks.ensemble import LANES
    from rths.controllers import ProposedController
    from rths.plant import PlantParams, plant_consts
    from rths.signals import ChirpSignal
    from rths.simulate import prepare_tracking

    d = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10.0, amplitude_m=5e-3, duration_s=duration_s).generate(FS)
    rng = np.random.default_rng(2026)
    spec = ProposedController(type="proposed")
    plants = [PlantParams(actuator={"m": float(rng.normal(80.0, 8.0))}, damper={"i": float(rng.uniform(0.0, 1.0))})
              for _ in range(runs)]
    prepared = [prepare_tracking(d, FS, spec, p, N_SUB) for p in plants]
    out = _time_ensemble(prepared, spec, plants[0], plant_consts(plants[0]), chunk, repeats)
    return {**out, "duration_s": duration_s, "chunk": chunk, "lanes": LANES}


def print_ensemble(e):
    print(f"ensemble: {e['runs']} perturbed runs of a {e['duration_s']:.0f} s chirp, proposed controller, servo plant "
          f"(m ~ N(80, 8) kg, i ~ U(0, 1) A), batches of {e['chunk']} runs, {e['lanes']} lanes a call, one core")
    for name, val, note in [
        ("ensemble mode", f"{e['ensemble_runs_per_s']:.0f} runs/s", f"{e['ensemble_s']:.2f} s for all; "
         f"{e['ok_runs']} ok; every lane's d^m equals its single run's: {e['identical']}"),
        ("single-run loop", f"{e['single_runs_per_s']:.0f} runs/s", f"{e['single_s']:.2f} s"),
        ("C yardstick, one run at a time", f"{e['c_runs_per_s']:.0f} runs/s", f"{e['c_s']:.2f} s"),
        ("ensemble / single", f"{e['ensemble_vs_single']:.2f}", ""),
        ("ensemble / C", f"{e['ensemble_vs_c']:.2f}", "target >= 2"),
        ("ensemble loops alone / C", f"{e['ensemble_loop_vs_c']:.2f}",
         f"{e['ensemble_loop_runs_per_s']:.0f} runs/s without the runs' Python set-up, which C leaves out"),
    ]:
        print(f"  {name:<32}  {val:>14}  {note}")


def ensemble_benchmark_silva2020(runs=ENSEMBLE_RUNS, duration_s=ENSEMBLE_S, chunk=64, repeats=3):
    """The same throughput on the RTHS benchmark's plant (``silva2020``; b1, b2, a3, k_e drawn per
    run as the benchmark's uncertainty, the same chirp at the same rate, ``proposed`` with a
    third-order nominal model like the identified one): ensemble mode against the single-run
    loop and the C yardstick (scripts/closed_loop.c with the benchmark's plant), whose d^m for the
    first plant must equal the single loop's."""
    from rths.blocks.builtin.silva2020 import silva2020_consts
    from rths.controllers import ProposedController
    from rths.plant import PlantParams
    from rths.signals import ChirpSignal
    from rths.simulate import prepare_tracking

    d = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10.0, amplitude_m=5e-3, duration_s=duration_s).generate(FS)
    rng = np.random.default_rng(2020)
    spec = ProposedController(type="proposed",
                              nominal={"numerator": [2.7e6], "denominator": [1.0, 275.0, 6.8e4, 2.7e6]})
    plants = [PlantParams(model="silva2020", silva2020={
        "b1": float(rng.normal(425, 3.3)), "b2": float(rng.normal(9.9976e4, 3.3e3)),
        "a3": float(rng.normal(3.3, 1.3)), "k_e": float(rng.normal(1.19e6, 5e4))}) for _ in range(runs)]
    prepared = [prepare_tracking(d, FS, spec, p, N_SUB) for p in plants]
    out = _time_ensemble(prepared, spec, plants[0], silva2020_consts(plants[0].silva2020), chunk, repeats)
    return {**out, "duration_s": duration_s}


def print_ensemble_silva2020(e):
    print(f"ensemble, the benchmark plant: {e['runs']} perturbed runs (b1, b2, a3, k_e) of the same chirp, proposed")
    for name, val, note in [
        ("ensemble mode", f"{e['ensemble_runs_per_s']:.0f} runs/s", f"{e['ensemble_s']:.2f} s for all; "
         f"{e['ok_runs']} ok; every lane's d^m equals its single run's: {e['identical']}"),
        ("single-run loop", f"{e['single_runs_per_s']:.0f} runs/s", f"{e['single_s']:.2f} s"),
        ("C yardstick, one run at a time", f"{e['c_runs_per_s']:.0f} runs/s",
         f"{e['c_s']:.2f} s; C vs numba max |dm diff| {e['c_vs_numba_max_abs_dm_m']:.1e} m"),
        ("ensemble / single", f"{e['ensemble_vs_single']:.2f}", ""),
        ("ensemble / C", f"{e['ensemble_vs_c']:.2f}", "target >= 2"),
        ("ensemble loops alone / C", f"{e['ensemble_loop_vs_c']:.2f}",
         f"{e['ensemble_loop_runs_per_s']:.0f} runs/s without the runs' Python set-up, which C leaves out"),
    ]:
        print(f"  {name:<32}  {val:>14}  {note}")


# ---- a user's block: the docs' example controller against its hand-written twin ----------------

def plugin_benchmark(repeats=5):
    """docs/examples/phase_lead_pi.py through the composed loop against the same arithmetic
    written by hand into a numba loop with the same plant (the speed a built-in would have), and
    the block's cold compile and warm cache load (child processes, fresh cache folder)."""
    from numba import njit

    from rths.blocks.kernels.plant import damper_force, plant_tick
    from rths.blocks.user import UserBlockSpec, resolve_block
    from rths.plant import PlantParams, plant_consts
    from rths.signals import ChirpSignal
    from rths.simulate import prepare_tracking

    examples = HERE.parent / "docs" / "examples"
    spec = UserBlockSpec.model_validate(resolve_block({"block": "phase_lead_pi.py:PhaseLeadPI"}, "controller",
                                                      examples))
    d = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10.0, amplitude_m=5e-3, duration_s=60.0).generate(FS)
    plant = PlantParams()
    P = plant_consts(plant)

    @njit(cache=False)
    def hand(d, x6, P, n_sub, h, b0, b1, a1, kp, half_ki_dt, dm):
        u1 = y1 = e1 = S = 0.0
        for k in range(d.shape[0]):
            x = x6[3]
            dm[k] = x
            f = damper_force(x6[4], x6[5], P)
            u = d[k]
            y = b0 * u + b1 * u1 - a1 * y1
            e = u - x
            S += half_ki_dt * (e + e1)
            u1, y1, e1 = u, y, e
            dc = y + kp * e + S
            x6[0], x6[1], x6[2], x6[3], x6[4], x6[5] = plant_tick(x6[0], x6[1], x6[2], x6[3], x6[4], x6[5], dc, n_sub,
                                                                  h, P)
        return f

    T, alpha, kp, ki, dt = 20e-3, 0.05, 2.0, 5.0, 1 / FS
    c = 2 / dt
    den = alpha * T * c + 1
    coeffs = ((T * c + 1) / den, (1 - T * c) / den, (1 - alpha * T * c) / den, kp, 0.5 * ki * dt)
    dm_hand = np.zeros(len(d))
    hand(d, np.zeros(6), P, N_SUB, 1 / (FS * N_SUB), *coeffs, dm_hand)
    pr = prepare_tracking(d, FS, spec, plant, N_SUB)
    pr.run()
    t_block, t_hand = [], []
    for _ in range(repeats):
        t_block.append(prepare_tracking(d, FS, spec, plant, N_SUB).run().kernel_s)
        t0 = time.perf_counter()
        hand(d, np.zeros(6), P, N_SUB, 1 / (FS * N_SUB), *coeffs, dm_hand)
        t_hand.append(time.perf_counter() - t0)
    same = bool(np.array_equal(prepare_tracking(d, FS, spec, plant, N_SUB).run().dm, dm_hand))
    script = ("import time; t0 = time.perf_counter(); import numpy as np\n"
              "from rths.blocks.user import UserBlockSpec, resolve_block\n"
              "from rths.simulate import prepare_tracking\n"
              f"spec = UserBlockSpec.model_validate(resolve_block({{'block': 'phase_lead_pi.py:PhaseLeadPI'}}, "
              f"'controller', {str(examples)!r}))\n"
              "pr = prepare_tracking(np.zeros(2048), 1024.0, spec)\n"
              "t1 = time.perf_counter(); pr.run(); t2 = time.perf_counter()\n"
              "print(t2 - t1)")
    loads = []
    with tempfile.TemporaryDirectory(prefix="rths-cache-") as cache:
        env = dict(os.environ, RTHS_NUMBA_CACHE_DIR=cache)
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
            loads.append(float(out.stdout.strip().splitlines()[-1]))
    ens = _plugin_ensemble(spec, repeats=max(2, repeats // 2))
    return {"block_s": min(t_block), "hand_s": min(t_hand), "ratio": min(t_block) / min(t_hand), "identical": same,
            "cold_first_run_s": loads[0], "warm_first_run_s": loads[1], **ens}


def _plugin_ensemble(spec, runs=128, duration_s=ENSEMBLE_S, chunk=64, repeats=2):
    """The user block in an ensemble: ``runs`` perturbed 20 s runs (moving mass and damper current
    drawn per run, as :func:`ensemble_benchmark`) in batches of ``chunk`` against the same runs one
    at a time, best of ``repeats`` each, interleaved; and whether every lane's d^m equals its
    single run's."""
    from rths.blocks.ensemble import run_lanes
    from rths.plant import PlantParams
    from rths.signals import ChirpSignal
    from rths.simulate import prepare_tracking

    d = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10.0, amplitude_m=5e-3, duration_s=duration_s).generate(FS)
    rng = np.random.default_rng(2026)
    plants = [PlantParams(actuator={"m": float(rng.normal(80.0, 8.0))}, damper={"i": float(rng.uniform(0.0, 1.0))})
              for _ in range(runs)]
    prepared = [prepare_tracking(d, FS, spec, p, N_SUB) for p in plants]
    run_lanes(prepared[:chunk])  # compile / load
    prepared[0].run()
    t_lanes, t_single = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(0, runs, chunk):
            run_lanes(prepared[i:i + chunk])
        t_lanes.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        singles = [pr.run() for pr in prepared]
        t_single.append(time.perf_counter() - t0)
    lanes = [r for i in range(0, runs, chunk) for r in run_lanes(prepared[i:i + chunk])]
    same = all(np.array_equal(pr.finish(lo).dm, si.dm) for pr, lo, si in zip(prepared, lanes, singles))
    return {"ensemble_runs": runs, "ensemble_s": min(t_lanes), "single_runs_s": min(t_single),
            "ensemble_vs_single": min(t_single) / min(t_lanes), "ensemble_identical": same}


def print_plugin(pl):
    print("user block: docs/examples/phase_lead_pi.py (phase lead + PI, Tustin) on the servo plant, 60 s chirp")
    for name, val, note in [
        ("composed loop with the block", f"{pl['block_s'] * 1e3:.1f} ms", ""),
        ("the same arithmetic by hand", f"{pl['hand_s'] * 1e3:.1f} ms", f"d^m identical: {pl['identical']}"),
        ("ratio block / hand-written", f"{pl['ratio']:.2f}", ""),
        ("first run, cold (compile)", f"{pl['cold_first_run_s']:.2f} s", "new process, empty cache"),
        ("first run, warm (cache load)", f"{pl['warm_first_run_s']:.2f} s", "second process, same cache"),
        ("in an ensemble / its single runs", f"{pl['ensemble_vs_single']:.2f}",
         f"{pl['ensemble_runs']} perturbed 20 s runs: {pl['ensemble_s']:.2f} s against {pl['single_runs_s']:.2f} s; "
         f"every lane's d^m equals its single run's: {pl['ensemble_identical']}; target >= 2"),
    ]:
        print(f"  {name:<32}  {val:>14}  {note}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=None, help="best-of-N repeats (default 10, --quick 3)")
    ap.add_argument("--quick", action="store_true", help="3 repeats and a 0.25 s pure-Python twin")
    ap.add_argument("--json", type=Path, default=None, help="also write the figures to this JSON file")
    ap.add_argument("--sweep-only", action="store_true", help="only the sweep benchmark (runner efficiency, speed-up)")
    ap.add_argument("--sweep-runs", type=int, default=SWEEP_RUNS, help="runs in the sweep benchmark")
    ap.add_argument("--ensemble-only", action="store_true", help="only the ensemble benchmark (and the user block's)")
    ap.add_argument("--_child", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._child:
        return child_cold(args._child[1]) if args._child[0] == "cold" else child_nojit(int(args._child[1]))
    if args.sweep_only:
        sw = sweep_benchmark(args.sweep_runs)
        print_sweep(sw)
        if args.json:
            args.json.write_text(json.dumps({"sweep": sw}, indent=2) + "\n")
        return
    if args.ensemble_only:
        en, es, pl = ensemble_benchmark(), ensemble_benchmark_silva2020(), plugin_benchmark()
        print_ensemble(en)
        print_ensemble_silva2020(es)
        print_plugin(pl)
        if args.json:
            args.json.write_text(json.dumps({"ensemble": en, "ensemble_silva2020": es, "plugin": pl}, indent=2) + "\n")
        return

    repeats = args.repeats or (3 if args.quick else 10)
    twin_ticks = 256 if args.quick else 1024
    import numba

    # 1. cold numba compile in a child with an empty cache folder
    with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
        dm_path = Path(cache) / "dm_cold.npy"
        cold = run_child(["--_child", "cold", str(dm_path)], {"NUMBA_CACHE_DIR": cache})
        dm_cold = np.load(dm_path)
    cold_compile_s = cold["first_call_s"] - cold["second_call_s"]

    # 2. first call in this process (from the on-disk cache if it is warm and current)
    d, spec, plant, P = make_case()
    n_ticks = len(d)
    t_first, status, k_stop, dm_nb = run_kernel(d, spec, plant, P)
    hits = sum(composed_loop_of(spec, plant).stats.cache_hits.values())
    cache_state = "warm (loaded from cache)" if hits else "cold (compiled now)"
    # the cache folder is named after every source of rths.blocks, and the composed loop after its
    # blocks' files, so a stale entry should be impossible: checked against the fresh compile
    stale = not np.array_equal(dm_nb, dm_cold, equal_nan=True)
    if stale:
        cache_state += ", STALE: differs from a fresh compile; delete the kernel cache (`rths cache` shows where)"
    if status != 0 or k_stop != n_ticks:
        sys.exit(f"kernel stopped early: status {status} at tick {k_stop}")

    # 3-4. numba and the C yardstick, interleaved round by round so that both see the same
    # machine load (a shared 2-core VM shows slow phases of several seconds); best of N each.
    # numba arrays are rebuilt for each call; C resets its state outside its timed region and
    # runs 2 loops per round (best taken), the first one warming caches and branch predictors.
    gcc_cmd, gcc_s = build_c(C_EXE, CFLAGS)
    gcc_cmd_noslp, _ = build_c(C_EXE_NOSLP, CFLAGS_NOSLP)
    times_nb, times_c, times_c2 = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        c_params(spec, plant, P, n_ticks).tofile(tmp / "params.bin")
        d.astype(np.float64).tofile(tmp / "d.bin")
        for _ in range(repeats):
            times_nb.append(run_kernel(d, spec, plant, P)[0])
            t, c_status, c_kstop, dm_c = run_c(C_EXE, tmp, 2)
            times_c.append(t)
            t, c2_status, c2_kstop, dm_c2 = run_c(C_EXE_NOSLP, tmp, 2)
            times_c2.append(t)
    nb_s, c_s, c2_s = min(times_nb), min(times_c), min(times_c2)
    max_diff = float(np.max(np.abs(dm_c - dm_nb)))
    max_diff2 = float(np.max(np.abs(dm_c2 - dm_nb)))
    max_rel = max_diff / float(np.max(np.abs(dm_nb)))

    # 5. pure-Python twin on the first second
    twin = run_child(["--_child", "nojit", str(twin_ticks)], {"NUMBA_DISABLE_JIT": "1"})
    twin_dm = np.asarray(twin["dm"])
    twin_diff = float(np.max(np.abs(twin_dm - dm_nb[:twin_ticks])))
    py_per_sim_s = twin["seconds"] / (twin_ticks / FS)

    # 6. vRTHS: the same kernel with the NS active, interleaved with the C vRTHS loop likewise
    ag, frame, rec, vr_spec, vr_plant, vr_P = make_vrths_case()
    vr_ticks = len(ag)
    nf = rec.n_floors
    _, vr_status, vr_kstop, vr_dm_nb, vr_fl_nb = run_vrths_kernel(ag, rec, vr_spec, vr_plant, vr_P)  # warm-up
    from rths.blocks.builtin.substructures import FrameParams, ShearFrameBlock

    vr_n_sigs = len(composed_loop_of(vr_spec, vr_plant, (ShearFrameBlock, FrameParams())).signatures)  # its own loop
    vt_nb, vt_c, vt_c2 = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        np.concatenate([c_params(vr_spec, vr_plant, vr_P, vr_ticks), c_frame_params(rec, VR_BOUND_M)]).tofile(
            tmp / "vr_params.bin")
        ag.tofile(tmp / "vr_ag.bin")
        for _ in range(repeats):
            vt_nb.append(run_vrths_kernel(ag, rec, vr_spec, vr_plant, vr_P)[0])
            t, vc_status, vc_kstop, vr_dm_c, vr_fl_c = run_c_vrths(C_EXE, tmp, 2, nf)
            vt_c.append(t)
            t, vc2_status, vc2_kstop, vr_dm_c2, vr_fl_c2 = run_c_vrths(C_EXE_NOSLP, tmp, 2, nf)
            vt_c2.append(t)
    vnb_s, vc_s, vc2_s = min(vt_nb), min(vt_c), min(vt_c2)
    vr_dm_diff, vr_dm_diff2 = max_abs_diff(vr_dm_c, vr_dm_nb), max_abs_diff(vr_dm_c2, vr_dm_nb)
    vr_f1_diff, vr_f1_diff2 = (max_abs_diff(vr_fl_c[:, 0], vr_fl_nb[:, 0]),
                               max_abs_diff(vr_fl_c2[:, 0], vr_fl_nb[:, 0]))
    vr_fl_diff, vr_fl_diff2 = max_abs_diff(vr_fl_c, vr_fl_nb), max_abs_diff(vr_fl_c2, vr_fl_nb)
    vr_sim_s = vr_ticks / FS

    sim_s = n_ticks / FS
    nb_per_sim_s = nb_s / sim_s
    sub_steps = n_ticks * N_SUB
    fig = {
        "case": {"fs_hz": FS, "n_sub": N_SUB, "duration_s": sim_s, "n_ticks": n_ticks, "controller": "proposed",
                 "signal": "chirp 0.1-10 Hz, 5 mm"},
        "machine": {"python": platform.python_version(), "numba": numba.__version__, "cpu": platform.processor()
                    or platform.machine(), "gcc": gcc_cmd, "gcc_noslp": gcc_cmd_noslp},
        "repeats": repeats,
        "numba_cold_compile_s": cold_compile_s,
        "numba_cold_first_call_s": cold["first_call_s"],
        "numba_import_s": cold["import_s"],
        "numba_first_call_here_s": t_first,
        "numba_cache_here": cache_state,
        "numba_cache_stale": stale,
        "numba_best_s": nb_s,
        "numba_median_s": float(np.median(times_nb)),
        "numba_ns_per_substep": 1e9 * nb_s / sub_steps,
        "numba_sim_s_per_wall_s": sim_s / nb_s,
        "c_best_s": c_s,
        "c_median_s": float(np.median(times_c)),
        "c_ns_per_substep": 1e9 * c_s / sub_steps,
        "c_sim_s_per_wall_s": sim_s / c_s,
        "ratio_numba_over_c": nb_s / c_s,
        "c_noslp_best_s": c2_s,
        "ratio_numba_over_c_noslp": nb_s / c2_s,
        "c_vs_numba_max_abs_dm_diff_m": max_diff,
        "c_noslp_vs_numba_max_abs_dm_diff_m": max_diff2,
        "c_vs_numba_max_rel_dm_diff": max_rel,
        "python_twin_ticks": twin_ticks,
        "python_twin_s": twin["seconds"],
        "python_s_per_sim_s": py_per_sim_s,
        "ratio_python_over_numba": py_per_sim_s / nb_per_sim_s,
        "python_twin_vs_numba_max_abs_dm_diff_m": twin_diff,
        "gcc_build_s": gcc_s,
        "vrths": {
            "case": {"fs_hz": FS, "n_sub": N_SUB, "duration_s": vr_sim_s, "n_ticks": vr_ticks,
                     "controller": "proposed", "structure": frame.name, "integrator": VR_INTEGRATOR,
                     "record": "el_centro", "pga_g": VR_PGA_G, "bound_m": VR_BOUND_M,
                     "ag_max_abs_m_s2": float(np.max(np.abs(ag))), "ns_state_len": len(rec.y0)},
            "numba_status": vr_status,
            "numba_k_stop": vr_kstop,
            "numba_signatures": vr_n_sigs,
            "numba_best_s": vnb_s,
            "numba_median_s": float(np.median(vt_nb)),
            "numba_ns_per_tick": 1e9 * vnb_s / vr_ticks,
            "numba_ns_per_substep": 1e9 * vnb_s / (vr_ticks * N_SUB),
            "numba_sim_s_per_wall_s": vr_sim_s / vnb_s,
            "c_best_s": vc_s,
            "c_median_s": float(np.median(vt_c)),
            "c_ns_per_tick": 1e9 * vc_s / vr_ticks,
            "c_sim_s_per_wall_s": vr_sim_s / vc_s,
            "ratio_numba_over_c": vnb_s / vc_s,
            "c_noslp_best_s": vc2_s,
            "c_noslp_ns_per_tick": 1e9 * vc2_s / vr_ticks,
            "ratio_numba_over_c_noslp": vnb_s / vc2_s,
            "c_vs_numba_max_abs_dm_diff_m": vr_dm_diff,
            "c_vs_numba_max_abs_ns_floor1_diff_m": vr_f1_diff,
            "c_vs_numba_max_abs_ns_floors_diff_m": vr_fl_diff,
            "c_noslp_vs_numba_max_abs_dm_diff_m": vr_dm_diff2,
            "c_noslp_vs_numba_max_abs_ns_floor1_diff_m": vr_f1_diff2,
            "c_noslp_vs_numba_max_abs_ns_floors_diff_m": vr_fl_diff2,
            "max_abs_dm_m": float(np.nanmax(np.abs(vr_dm_nb))),
            "max_abs_ns_floor1_m": float(np.nanmax(np.abs(vr_fl_nb[:, 0]))),
        },
    }

    rows = [
        ("numba cold compile (fresh NUMBA_CACHE_DIR)", f"{cold_compile_s:.2f} s",
         f"first call {cold['first_call_s']:.2f} s, import {cold['import_s']:.2f} s"),
        ("numba first call, this process", f"{t_first:.3f} s", f"cache {cache_state}"),
        (f"numba kernel, 60 s chirp, best of {repeats}", f"{nb_s * 1e3:.1f} ms",
         f"median {np.median(times_nb) * 1e3:.1f} ms"),
        ("  per plant sub-step", f"{fig['numba_ns_per_substep']:.1f} ns", f"{sub_steps} sub-steps"),
        ("  simulated s per wall s", f"{fig['numba_sim_s_per_wall_s']:.0f}", ""),
        (f"C yardstick, best of {repeats}", f"{c_s * 1e3:.1f} ms",
         f"median {np.median(times_c) * 1e3:.1f} ms, {fig['c_ns_per_substep']:.1f} ns/sub-step"),
        ("ratio numba / C", f"{nb_s / c_s:.2f}", "target <= 1.3"),
        ("C vs numba max |dm diff|", f"{max_diff:.2e} m", f"relative {max_rel:.1e}, tol {TOL_M:.0e} m"),
        (f"C, -fno-tree-slp-vectorize, best of {repeats}", f"{c2_s * 1e3:.1f} ms",
         f"{1e9 * c2_s / sub_steps:.1f} ns/sub-step, |dm diff| {max_diff2:.1e} m"),
        ("ratio numba / C (SLP off)", f"{nb_s / c2_s:.2f}", ""),
        (f"pure-Python twin ({twin_ticks} ticks)", f"{py_per_sim_s:.2f} s/sim s",
         f"{twin['seconds']:.2f} s wall, |dm diff| {twin_diff:.1e} m"),
        ("ratio Python / numba (per sim s)", f"{py_per_sim_s / nb_per_sim_s:.0f}", ""),
    ]
    vr_rows = [
        (f"numba kernel, {vr_sim_s:.2f} s vRTHS, best of {repeats}", f"{vnb_s * 1e3:.1f} ms",
         f"median {np.median(vt_nb) * 1e3:.1f} ms"),
        ("  per tick", f"{1e9 * vnb_s / vr_ticks:.1f} ns",
         f"{vr_ticks} ticks, {1e9 * vnb_s / (vr_ticks * N_SUB):.1f} ns/sub-step"),
        ("  simulated s per wall s", f"{vr_sim_s / vnb_s:.0f}", ""),
        (f"C yardstick, best of {repeats}", f"{vc_s * 1e3:.1f} ms",
         f"median {np.median(vt_c) * 1e3:.1f} ms, {1e9 * vc_s / vr_ticks:.1f} ns/tick"),
        ("ratio numba / C", f"{vnb_s / vc_s:.2f}", "target <= 1.3"),
        ("C vs numba max |dm diff|", f"{vr_dm_diff:.2e} m", f"tol {TOL_M:.0e} m"),
        ("C vs numba max |NS floor-1 diff|", f"{vr_f1_diff:.2e} m",
         f"all {nf} floors {vr_fl_diff:.1e} m, tol {TOL_M:.0e} m"),
        (f"C, -fno-tree-slp-vectorize, best of {repeats}", f"{vc2_s * 1e3:.1f} ms",
         f"{1e9 * vc2_s / vr_ticks:.1f} ns/tick, |dm diff| {vr_dm_diff2:.1e} m, |floor-1 diff| {vr_f1_diff2:.1e} m"),
        ("ratio numba / C (SLP off)", f"{vnb_s / vc2_s:.2f}", ""),
    ]
    # column widths from the tracking rows alone, so that their lines read as before
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    print(f"closed-loop benchmark: proposed controller, {sim_s:.0f} s chirp, fs {FS:.0f} Hz, n_sub {N_SUB}")
    for name, val, note in rows:
        print(f"  {name:<{w0}}  {val:>{w1}}  {note}")
    print(f"vRTHS: {frame.name}, {VR_INTEGRATOR}, El Centro at {VR_PGA_G:g} g ({vr_sim_s:.2f} s, {vr_ticks} ticks), "
          f"proposed controller, fs {FS:.0f} Hz, n_sub {N_SUB}, bound {VR_BOUND_M:.1f} m")
    for name, val, note in vr_rows:
        print(f"  {name:<{w0}}  {val:>{w1}}  {note}")

    sw = sweep_benchmark(args.sweep_runs)
    print_sweep(sw)
    fig["sweep"] = sw
    en, es, pl = ensemble_benchmark(), ensemble_benchmark_silva2020(), plugin_benchmark()
    print_ensemble(en)
    print_ensemble_silva2020(es)
    print_plugin(pl)
    fig["ensemble"], fig["ensemble_silva2020"], fig["plugin"] = en, es, pl
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(fig, indent=2) + "\n")
    if not sw["tables_identical"]:
        sys.exit("FAIL: the sweep's tables differ between serial and --jobs 2")
    for name, st, ks, diff in (("C", c_status, c_kstop, max_diff), ("C (SLP off)", c2_status, c2_kstop, max_diff2)):
        if st != 0 or ks != n_ticks:
            sys.exit(f"FAIL: {name} yardstick stopped early: status {st} at tick {ks}")
        if not diff <= TOL_M:
            sys.exit(f"FAIL: {name} and numba d^m differ by {diff:.3e} m (> {TOL_M:.0e} m)")
    if vr_status != 0 or vr_kstop != vr_ticks:
        sys.exit(f"FAIL: numba vRTHS kernel stopped early: status {vr_status} at tick {vr_kstop}")
    for name, st, ks, ddm, df1 in (("C", vc_status, vc_kstop, vr_dm_diff, vr_f1_diff),
                                   ("C (SLP off)", vc2_status, vc2_kstop, vr_dm_diff2, vr_f1_diff2)):
        if st != 0 or ks != vr_ticks:
            sys.exit(f"FAIL: {name} vRTHS yardstick stopped early: status {st} at tick {ks}")
        if not ddm <= TOL_M:
            sys.exit(f"FAIL: vRTHS: {name} and numba d^m differ by {ddm:.3e} m (> {TOL_M:.0e} m)")
        if not df1 <= TOL_M:
            sys.exit(f"FAIL: vRTHS: {name} and numba NS floor 1 differ by {df1:.3e} m (> {TOL_M:.0e} m)")


if __name__ == "__main__":
    main()
