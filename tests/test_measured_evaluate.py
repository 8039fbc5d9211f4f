"""``rths evaluate``: indicators of a written test file equal the simulation's own.

The 'rig' is rths's closed loop with sensor noise on; its histories are written in the formats
a DAQ exports (mm with a header block, m in MAT and Parquet) and evaluated back.
"""

import json
import shutil
import textwrap

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from helpers import invoke
from measured_files import tracking_run, write_mat, write_parquet, write_text

from rths.indicators import IndicatorSettings, tracking_indicators

J = ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct", "ate_max_mm", "ate_mean_mm"]


@pytest.fixture(scope="module")
def run():
    return tracking_run(fs=1024.0, duration_s=10.0)


def _expected(res, profile):
    return tracking_indicators(res.d, res.dm, res.fs, IndicatorSettings(profile=profile))


def _files(tmp_path, res):
    t = res.t
    csv = write_text(tmp_path / "rig_mm.csv", {"Time [s]": t, "Target [mm]": 1e3 * res.d, "Command [mm]": 1e3 * res.dc,
                                               "Measured [mm]": 1e3 * res.dm, "Force [kN]": 1e-3 * res.force},
                     fs=res.fs)
    mat = write_mat(tmp_path / "rig_m.mat", {"target": res.d, "measured": res.dm}, fs=res.fs, units="m")
    par = write_parquet(tmp_path / "rig_m.parquet", {"t_s": t, "d_m": res.d, "dm_m": res.dm, "dc_m": res.dc})
    return csv, mat, par


def test_indicators_from_written_files_equal_the_simulation(tmp_path, run):
    csv, mat, par = _files(tmp_path, run)
    r = invoke("evaluate", csv, mat, par, "--out", tmp_path / "res", "--name", "rig")
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(tmp_path / "res" / "rig" / "indicators.parquet")
    assert list(df["signal"]) == ["rig_mm", "rig_mm", "rig_m", "rig_m", "rig_m-2", "rig_m-2"]
    assert list(df["indicators.profile"]) == ["seed", "silva2020"] * 3
    assert (df["status"] == "ok").all() and df["run_id"].is_unique
    for _, row in df.iterrows():
        want = _expected(run, row["indicators.profile"])
        for c in J:
            if row["signal"] == "rig_mm":  # mm -> m: round-off only
                assert row[c] == pytest.approx(want[c], rel=1e-12, abs=1e-15), c
            else:  # metres, binary: bit for bit
                assert row[c] == want[c], c
    # the seed and silva2020 profiles differ where they should (J2's definition)
    assert df["j2_nrms_pct"].iloc[0] != df["j2_nrms_pct"].iloc[1]


def test_table_has_the_simulation_table_layout(tmp_path, run):
    csv, _, _ = _files(tmp_path, run)
    assert invoke("evaluate", csv, "--out", tmp_path / "res", "-q").exit_code == 0
    table = pq.read_table(tmp_path / "res" / "measured" / "indicators.parquet")
    from rths.columns import INDICATOR_COLUMNS, MEASUREMENT_COLUMNS

    assert table.column_names == ["run_id", "study", "signal", "controller", "status", *INDICATOR_COLUMNS,
                                  "indicators.profile", "fail_time_s", "message", *MEASUREMENT_COLUMNS]
    meta = table.schema.metadata
    assert {b"rths.config", b"rths.source", b"rths.version", b"rths.libraries"} <= set(meta)
    cfg = json.loads(meta[b"rths.config"])
    assert cfg["kind"] == "evaluate" and cfg["indicators"]["profiles"] == ["seed", "silva2020"]
    summary = pd.read_parquet(tmp_path / "res" / "measured" / "summary.parquet")
    assert list(summary["indicators.profile"]) == ["seed", "silva2020"]
    rid = table.column("run_id")[0].as_py()
    rec = json.loads((tmp_path / "res" / "measured" / "runs" / f"{rid}.json").read_text())
    assert rec["params"]["sample_rate_hz"] == 1024.0 and rec["params"]["data"]["units"]["measured"] == "mm"
    h = pd.read_parquet(tmp_path / "res" / "measured" / "histories" / f"{rid}.parquet")
    np.testing.assert_allclose(h["dm_m"], run.dm, rtol=1e-14, atol=1e-18)


STUDY = """\
study: sim
save_histories: true
plant: {sensor_noise: {displacement_rms_m: 2e-6, force_rms_n: 2, seed: 5}}
signals:
  chirp: {type: chirp, f0_hz: 0.2, f1_hz: 6, amplitude_m: 0.005, duration_s: 6, ramp_s: 0.5}
vrths:
  records: {syn: {type: synthetic, seed: 1, duration_s: 6, dt: 0.005}}
  scaling: {pga_g: [0.3]}
controllers: {im: {}, proposed: {}}
sweep:
  indicators.profile: [seed, silva2020]
"""


def test_rths_history_files_evaluate_to_their_own_rows(tmp_path):
    """A simulation's saved histories (tracking and vRTHS) evaluated as tests: every indicator
    column, J4-J9 included, equals the simulation's row, in both profiles."""
    cfg = tmp_path / "sim.yaml"
    cfg.write_text(textwrap.dedent(STUDY))
    r = invoke("run", cfg, "--out", tmp_path / "res", "-q")
    assert r.exit_code == 0, r.output
    sim = pd.read_parquet(tmp_path / "res" / "sim" / "indicators.parquet")
    seed_rows = sim[sim["indicators.profile"] == "seed"]
    files = [tmp_path / "res" / "sim" / "histories" / f"{rid}.parquet" for rid in seed_rows["run_id"]]
    r = invoke("evaluate", *files, "--out", tmp_path / "res", "--name", "ev", "-q")
    assert r.exit_code == 0, r.output
    ev = pd.read_parquet(tmp_path / "res" / "ev" / "indicators.parquet")
    # (a lab's file records the reading, not the true piston position: J1-J3 of the simulation's true
    # position, the *_true columns, have no counterpart in a test's evaluation)
    cols = [c for c in sim.columns if c.startswith(("j", "ate_")) and "_true_" not in c]
    assert any(c.startswith("j9_") for c in cols)
    for i, (_, s) in enumerate(seed_rows.iterrows()):
        for profile in ("seed", "silva2020"):
            want = sim[(sim["signal"] == s["signal"]) & (sim["controller"] == s["controller"])
                       & (sim["indicators.profile"] == profile)].iloc[0]
            got = ev[(ev["signal"] == files[i].stem) & (ev["indicators.profile"] == profile)].iloc[0]
            for c in cols:
                if pd.isna(want[c]):
                    assert pd.isna(got[c]), c
                else:
                    assert got[c] == want[c], (s["signal"], s["controller"], profile, c)


@pytest.mark.slow
def test_check_plot_and_report_work_on_tests(tmp_path, run):
    csv, _, par = _files(tmp_path, run)
    assert invoke("evaluate", csv, par, "--out", tmp_path / "a", "-q").exit_code == 0
    shutil.copytree(tmp_path / "a", tmp_path / "base")
    r = invoke("check", tmp_path / "a", "--baseline", tmp_path / "base")
    assert r.exit_code == 0 and r.output.strip().endswith("4 passed, 0 failed"), r.output
    # another test under the same name: a regression
    res2 = tracking_run(fs=1024.0, duration_s=10.0, controller="im")
    (tmp_path / "b").mkdir()
    _files(tmp_path / "b", res2)
    assert invoke("evaluate", tmp_path / "b" / "rig_mm.csv", tmp_path / "b" / "rig_m.parquet", "--out",
                  tmp_path / "b" / "res", "-q").exit_code == 0
    r = invoke("check", tmp_path / "b" / "res", "--baseline", tmp_path / "base")
    assert r.exit_code == 1 and r.output.strip().endswith("0 passed, 4 failed"), r.output
    r = invoke("plot", tmp_path / "a")
    assert r.exit_code == 0, r.output
    names = {p.split("/")[-1] for p in r.output.split()}
    assert {"tracking_rig_mm_test.png", "dm_rig_mm_test.png", "hysteresis_rig_mm_test.png"} <= names
    r = invoke("report", tmp_path / "a")
    assert r.exit_code == 0, r.output


def test_bad_files_and_flags_exit_2_naming_file_and_line(tmp_path, run):
    csv, _, _ = _files(tmp_path, run)
    r = invoke("evaluate", csv, "--column", "measured=lvdt", "--out", tmp_path / "r")
    assert r.exit_code == 2 and f"{csv}:6: columns.measured: no column 'lvdt'" in r.output
    lines = csv.read_text().splitlines()
    lines[99] = lines[99].replace(lines[99].split(",")[1], "x1")
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    r = invoke("evaluate", bad, "--out", tmp_path / "r")
    assert r.exit_code == 2 and f"{bad}:100: column 'Target [mm]': expected a number, found 'x1'" in r.output
    r = invoke("evaluate", csv, "--sample-rate", "0", "--out", tmp_path / "r")
    assert r.exit_code == 2 and "--sample-rate (flag): data.sample_rate_hz" in r.output
    cfg = tmp_path / "ev.yaml"
    cfg.write_text("study: x\ndata:\n  units: inch\n  gaps: maybe\n")
    r = invoke("evaluate", csv, "--config", cfg, "--out", tmp_path / "r")
    assert r.exit_code == 2 and f"{cfg}:3: data.units" in r.output and f"{cfg}:4: data.gaps" in r.output
    r = invoke("evaluate", csv, "--set", "indicators.window.start_s=100", "--out", tmp_path / "r")
    assert r.exit_code == 2 and "indicators.window" in r.output
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").rglob("indicators.parquet"))


def test_evaluate_format_csv_and_json_are_the_table_rows(tmp_path, run):
    import io

    csv, mat, _ = _files(tmp_path, run)
    r = invoke("evaluate", csv, mat, "--out", tmp_path / "res", "--name", "rig", "--format", "csv")
    assert r.exit_code == 0, r.output
    want = pd.read_parquet(tmp_path / "res" / "rig" / "indicators.parquet")
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
    got = pd.read_csv(io.StringIO(r.stdout), dtype={"run_id": str}, **exact)
    cols = ["run_id", "study", "signal", "indicators.profile", *J]
    assert list(got.columns) == cols and len(got) == 4
    pd.testing.assert_frame_equal(got, want[cols], check_dtype=False)
    assert "4 rows ->" in r.stderr and "4 rows ->" not in r.stdout
    r = invoke("evaluate", csv, mat, "--out", tmp_path / "res", "--name", "rig", "--format", "json", "-q")
    rows = json.loads(r.stdout)
    assert [x["j2_nrms_pct"] for x in rows] == list(want["j2_nrms_pct"])
