"""``rths replay``: a measured command through a configured plant, against known answers."""

import json

import naive
import numpy as np
import pandas as pd
import pytest
from helpers import invoke
from measured_files import tracking_run, write_text

from rths.identification import fit_pct
from rths.measured.frf import xcorr_delay
from rths.measured.validation import default_substeps, replay
from rths.plant import ActuatorParams, DamperParams, PlantParams
from rths.signals import ChirpSignal

FS = 1000.0
RIG = PlantParams(actuator=ActuatorParams(m=100.0), damper=DamperParams(i=0.5))  # not the default plant


def _chirp(duration_s=20.0):
    return ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10, amplitude_m=0.005, duration_s=duration_s).generate(FS)


def test_replay_is_the_held_command_through_the_naive_plant():
    u = _chirp(0.4)
    res = replay(RIG, u, FS, 3)
    pl = naive.NaivePlant(RIG)
    s, want = [0.0] * 6, []
    for uk in u:
        want.append(s[3])
        s = naive.rk4_tick(s, uk, 3, 1.0 / FS, pl)
    np.testing.assert_allclose(res.dm, want, rtol=1e-10, atol=1e-15)


def test_replay_of_the_ideal_plant_is_the_command_one_sample_later():
    u = _chirp(1.0)
    res = replay(PlantParams(model="ideal"), u, FS, 2)
    assert res.dm[0] == 0.0
    np.testing.assert_array_equal(res.dm[1:], u[:-1])


def test_replayed_closed_loop_command_gives_the_rigs_response():
    """A tracking run with sensor noise: its command replayed through its plant is the true
    piston position, i.e. the measured one less the noise that was drawn, bit for bit."""
    res = tracking_run(fs=1024.0, duration_s=5.0)
    plant = PlantParams(sensor_noise={"displacement_rms_m": 2e-6, "force_rms_n": 2.0, "seed": 3})
    noise_d, _ = plant.sensor_noise.draw(len(res.dm))
    r = replay(plant, res.dc, 1024.0, 2)
    np.testing.assert_array_equal(r.dm + noise_d, res.dm)


def _rig_file(tmp_path, plant, sigma=2e-6, seed=1, name="rig.csv"):
    u = _chirp()
    x = replay(plant, u, FS, default_substeps(FS)).dm
    noise = sigma * np.random.default_rng(seed).standard_normal(len(u))
    path = write_text(tmp_path / name, {"Time [s]": np.arange(len(u)) / FS, "Command [mm]": 1e3 * u,
                                        "Measured [mm]": 1e3 * (x + noise)}, fs=FS)
    return path, u, x, noise


def test_the_rigs_own_plant_reproduces_it_up_to_the_noise(tmp_path):
    path, u, x, noise = _rig_file(tmp_path, PlantParams())
    r = invoke("replay", path, "--out", tmp_path / "res", "--name", "same")
    assert r.exit_code == 0, r.output
    row = pd.read_parquet(tmp_path / "res" / "same" / "validation.parquet").iloc[0]
    assert row["status"] == "ok" and row["substeps"] == 3
    y = x + noise
    assert row["fit_pct"] == pytest.approx(100 * (1 - np.linalg.norm(noise) / np.linalg.norm(y - y.mean())), rel=1e-9)
    assert abs(row["delay_difference_ms"]) < 0.02 and row["frf_error_pct"] < 0.3
    assert row["rms_error_mm"] == pytest.approx(1e3 * np.sqrt(np.mean(noise ** 2)), rel=1e-6)
    for f in ("replay_rig.png", "replay_bode_rig.png"):
        assert (tmp_path / "res" / "same" / "figures" / f).stat().st_size > 10_000


def test_another_plant_shows_its_fit_delay_and_frf_error(tmp_path):
    path, u, x, noise = _rig_file(tmp_path, RIG)
    r = invoke("replay", path, "--study", "example:quickstart", "--out", tmp_path / "res")
    assert r.exit_code == 0, r.output
    row = pd.read_parquet(tmp_path / "res" / "replay" / "validation.parquet").iloc[0]
    x_nom = replay(PlantParams(), u, FS, default_substeps(FS)).dm
    want = xcorr_delay(u, x_nom, FS)[1] - xcorr_delay(u, x, FS)[1]  # model - measured, noise-free
    assert want < -0.05  # the heavier, damped rig is slower than the default plant
    assert row["delay_difference_ms"] == pytest.approx(want, abs=0.02)
    assert row["fit_pct"] == pytest.approx(fit_pct(x + noise, x_nom), rel=1e-9)
    assert 0.2 < row["frf_error_pct"] < 5
    body = json.loads((tmp_path / "res" / "replay" / "validation.json").read_text())
    assert body["provenance"]["config"]["plant"]["actuator"]["m"] == 80.0


def test_bad_input_exits_2(tmp_path):
    path, *_ = _rig_file(tmp_path, PlantParams(), name="ok.csv")
    r = invoke("replay", path, "--column", "command=cmd", "--out", tmp_path / "r")
    assert r.exit_code == 2 and f"{path}:6: columns.command: no column 'cmd'" in r.output
    r = invoke("replay", path, "--study", "example:paper/experiments", "--out", tmp_path / "r")
    assert r.exit_code == 2 and "--study-name" in r.output
    r = invoke("replay", path, "--set", "plant.actuator.m=-1", "--out", tmp_path / "r")
    assert r.exit_code == 2 and "--set plant.actuator.m: plant.actuator.m" in r.output
