"""What a score is computed on: the sensor's reading that a lab records (the measurement sensors:
noise, A/D), before any processing in the loop (a filter that feeds the controller only). J1-J9 and
the ``dm_m`` history come from the recording; J1-J3 of the true piston position are extra columns."""

import re
import textwrap

import numpy as np
import pandas as pd
import pytest
from helpers import invoke

from rths.blocks.loader import BlockRefError
from rths.blocks.user import UserBlockSpec, resolve_block
from rths.controllers import ProposedController
from rths.indicators import tracking_indicators
from rths.plant import PlantParams
from rths.sensors import BandLimitedNoise
from rths.simulate import prepare_tracking, simulate_tracking

FS = 1024.0

FILTERS = '''\
from typing import NamedTuple
import numpy as np
from rths.blocks import BlockParams, SensorBlock


class LowPassState(NamedTuple):
    a: float
    y: np.ndarray  # (1,) the filter's state


class KeptState(NamedTuple):
    a: float
    y: np.ndarray
    out: np.ndarray  # (N,) the filter's output


def _setup(p, ctx):
    return LowPassState(float(np.exp(-2 * np.pi * 200.0 / ctx.fs)), np.zeros(1))


class LowPass(SensorBlock):
    """A 200 Hz first-order low-pass on d^m that feeds the controller only."""

    name = "low_pass"
    role = "processing"
    State = LowPassState
    setup = staticmethod(_setup)

    @staticmethod
    def measure(s, k, x, f):
        s.y[0] = s.a * s.y[0] + (1.0 - s.a) * x
        return s.y[0], f


class LowPassRecorded(LowPass):
    """The same filter declared a measurement: its output is what the lab would record."""

    name = "low_pass_recorded"
    role = "measurement"


class LowPassKept(LowPass):
    """The processing filter keeping its output as a history (a column of the history table)."""

    name = "low_pass_kept"
    State = KeptState

    @staticmethod
    def setup(p, ctx):
        return KeptState(float(np.exp(-2 * np.pi * 200.0 / ctx.fs)), np.zeros(1), ctx.zeros(ctx.n_ticks))

    histories = {"filtered_m": "out"}

    @staticmethod
    def measure(s, k, x, f):
        s.y[0] = s.a * s.y[0] + (1.0 - s.a) * x
        s.out[k] = s.y[0]
        return s.y[0], f


class Undeclared(SensorBlock):
    name = "undeclared"
    State = LowPassState
    setup = staticmethod(_setup)

    @staticmethod
    def measure(s, k, x, f):
        return x, f
'''


@pytest.fixture
def filters(tmp_path):
    (tmp_path / "filters.py").write_text(FILTERS)
    return lambda name: UserBlockSpec.model_validate(resolve_block({"block": f"filters.py:{name}"}, "sensor",
                                                                    tmp_path))


def chirp(seconds=4.0):
    t = np.arange(int(seconds * FS)) / FS
    return 0.004 * np.sin(2 * np.pi * (0.5 * t + 0.5 * t * t))


@pytest.mark.slow
def test_a_processing_sensor_changes_the_loop_not_the_recording(filters):
    d = chirp()
    ctrl = ProposedController(type="proposed")
    plain = simulate_tracking(d, FS, ctrl)
    proc = simulate_tracking(d, FS, ctrl, sensors=[filters("LowPass")])
    rec = simulate_tracking(d, FS, ctrl, sensors=[filters("LowPassRecorded")])
    assert plain.x_true is None and proc.x_true is not None
    # processing: the recorded d^m is the plant's own position (no measurement sensor), while the
    # controller saw the filtered one (so the loop, and the piston, move differently)
    np.testing.assert_array_equal(proc.dm, proc.x_true)
    assert np.abs(proc.dm - plain.dm).max() > 1e-6
    # a measurement: the recorded d^m is the filter's output, not the piston's
    assert np.abs(rec.dm - rec.x_true).max() > 1e-6
    # the criteria: computed on the recording, whichever the role
    j = tracking_indicators(proc.d, proc.dm, FS)
    j_filtered = tracking_indicators(rec.d, rec.dm, FS)
    assert j["j2_nrms_pct"] != j_filtered["j2_nrms_pct"]


def test_sensor_roles_are_declared_and_ordered(filters, tmp_path):
    d = chirp(0.5)
    role = r"filters.py:\d+.*role = \"measurement\".*role = \"processing\""
    with pytest.raises(BlockRefError, match=role):  # when a config names it
        filters("Undeclared")
    from rths.blocks.user import _digest

    path = tmp_path / "filters.py"  # a spec made without the loader: the composer refuses it too
    undeclared = UserBlockSpec(type="block", block="filters.py:Undeclared", path=str(path), cls="Undeclared",
                               sha256=_digest(path))
    with pytest.raises(TypeError, match=role):
        simulate_tracking(d, FS, sensors=[undeclared])
    noise = BandLimitedNoise(type="band_limited_noise", seed=1, displacement_power=1e-12)
    with pytest.raises(TypeError, match=r"sensor 1 \('band_limited_noise'\) is a measurement after sensor 0 "
                                        r"\('low_pass'\)"):
        simulate_tracking(d, FS, sensors=[filters("LowPass"), noise])
    ok = simulate_tracking(d, FS, sensors=[noise, filters("LowPass")])  # measurements first: fine
    assert ok.status == "ok" and np.abs(ok.dm - ok.x_true).max() > 0  # the noise is in the recording


def test_validate_refuses_a_sensor_that_measures_and_declares_no_role(filters, tmp_path):
    """The role is checked when the config is loaded: ``rths validate`` says it (exit 2), with the
    block's file and line and the two roles, before any run."""
    filters("LowPass")  # writes filters.py beside the config
    cfg = tmp_path / "norole.yaml"
    cfg.write_text(textwrap.dedent("""\
        study: norole
        signals: {s: {type: sine, frequency_hz: 2, amplitude_m: 0.004, duration_s: 1}}
        sensors: [{block: filters.py:Undeclared}]
        controllers: {none: {}}
        """))
    r = invoke("validate", cfg)
    assert r.exit_code == 2, r.output
    assert re.search(r"norole.yaml:3: sensors.0.*filters.py:\d+.*role = \"measurement\".*role = \"processing\"",
                     r.output, re.S), r.output


def test_a_user_sensor_keeps_its_declared_history(filters):
    """A sensor's ``histories`` reach the result (and the history table) as a controller's do: the
    filter's output, against the same recursion in numpy."""
    d = chirp(0.5)
    res = simulate_tracking(d, FS, sensors=[filters("LowPassKept")])
    a = np.exp(-2 * np.pi * 200.0 / FS)
    x = res.x_true
    y, twin = 0.0, np.empty(len(x))
    for k in range(len(x)):
        y = a * y + (1.0 - a) * x[k]
        twin[k] = y
    np.testing.assert_array_equal(res.histories["filtered_m"], twin)


def test_true_j_columns_beside_the_recorded_ones(tmp_path):
    cfg = tmp_path / "n.yaml"
    cfg.write_text(textwrap.dedent("""\
        study: noisy
        sensors: [{type: band_limited_noise, displacement_power: 1e-11, seed: 4}]
        signals: {s: {type: sine, frequency_hz: 2, amplitude_m: 0.004, duration_s: 2}}
        controllers: {proposed: {}}
        save_histories: true
        """))
    out = tmp_path / "res"
    r = invoke("run", cfg, "--out", out, "-q")
    assert r.exit_code == 0, r.output
    (row,) = pd.read_parquet(out / "noisy" / "indicators.parquet").to_dict("records")
    h = pd.read_parquet(next((out / "noisy" / "histories").glob("*.parquet")))
    assert {"dm_m", "x_m"} <= set(h.columns) and np.abs(h.dm_m - h.x_m).max() > 0
    true = tracking_indicators(h.d_m.to_numpy(), h.x_m.to_numpy(), FS)
    recorded = tracking_indicators(h.d_m.to_numpy(), h.dm_m.to_numpy(), FS)
    assert row["j2_nrms_pct"] == recorded["j2_nrms_pct"] and row["j2_nrms_true_pct"] == true["j2_nrms_pct"]
    assert row["j3_peak_true_pct"] == true["j3_peak_pct"] and row["j1_delay_true_ms"] == true["j1_delay_ms"]
    assert row["j2_nrms_true_pct"] < row["j2_nrms_pct"]  # the noise is in the recorded reading only
    # a study without measuring sensors has no such columns (d^m is the piston's position there)
    sensors = "sensors: [{type: band_limited_noise, displacement_power: 1e-11, seed: 4}]\n"
    cfg.write_text(cfg.read_text().replace(sensors, ""))
    r = invoke("run", cfg, "--out", tmp_path / "res2", "-q")
    assert "j2_nrms_true_pct" not in pd.read_parquet(tmp_path / "res2" / "noisy" / "indicators.parquet").columns


@pytest.mark.slow
def test_lanes_with_a_processing_sensor_equal_single_runs(filters):
    from rths.blocks.ensemble import run_lanes

    d = chirp(2.0)
    plants = [PlantParams(actuator={"m": m}) for m in (70.0, 80.0, 90.0)]
    prepared = [prepare_tracking(d, FS, ProposedController(type="proposed"), p, 2,
                                 [BandLimitedNoise(type="band_limited_noise", seed=i, displacement_power=1e-12),
                                  filters("LowPass")]) for i, p in enumerate(plants)]
    loops = run_lanes(prepared)
    assert max(loop.lanes for loop in loops) == 3
    for pr, loop in zip(prepared, loops):
        lane, alone = pr.finish(loop), pr.run()
        for name in ("dm", "dc", "force", "x_true"):
            np.testing.assert_array_equal(getattr(lane, name), getattr(alone, name), err_msg=name)
