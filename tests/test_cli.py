"""The command line through typer's CliRunner: quickstart, bad configs, resume, --jobs."""

import json

import pandas as pd
import pyarrow.parquet as pq
import pytest
from helpers import UNSTABLE_STUDY, invoke, write

from rths.bundled import example_path
from rths.columns import MEASUREMENT_COLUMNS
from rths.run import execute as execute_mod

QUICKSTART = example_path("quickstart")

SMALL = """\
study: small
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}
  chirp: {type: chirp, f0_hz: 0.5, f1_hz: 5.0, amplitude_m: 0.005, duration_s: 1.0}
controllers:
  none: {}
  im: {nominal: {paper_table4: 2}}
  proposed: {}
sweep:
  controllers.proposed.kp: [1.0, 2.0]
"""


def test_quickstart_runs_and_orders_controllers(tmp_path):
    res = invoke("run", QUICKSTART, "--out", tmp_path, "--quiet")
    assert res.exit_code == 0, res.output
    df = pd.read_parquet(tmp_path / "quickstart" / "indicators.parquet")
    assert len(df) == 12 and (df["status"] == "ok").all()  # 2 signals + 1 vRTHS record, x 4 controllers
    for col in ["run_id", "study", "signal", "controller", "status", "j1_delay_ms", "j2_nrms_pct",
                "j3_peak_pct", "wall_s"]:
        assert col in df.columns
    chirp = df[df["signal"] == "chirp"].set_index("controller")
    j2 = chirp["j2_nrms_pct"]
    assert j2["none"] > j2["im"] > j2["aem_ac"] > j2["proposed"]
    assert chirp.loc["proposed", "j1_delay_ms"] == 0.0
    meta = pq.read_schema(tmp_path / "quickstart" / "indicators.parquet").metadata
    cfg = json.loads(meta[b"rths.config"])
    assert cfg["study"] == "quickstart" and cfg["sample_rate_hz"] == 1024
    libs = json.loads(meta[b"rths.libraries"])
    assert {"numpy", "numba", "scipy", "pyarrow"} <= set(libs)
    assert meta[b"rths.version"]


@pytest.mark.parametrize(
    "body, line, field, words",
    [
        ("study: s\nsignals:\n  a: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1}\n"
         "controllers:\n  none: {}\ncolour: red\n", 6, "colour", "unknown key"),
        ("study: s\nsignals:\n  a: {type: sine, frequency_hz: 2, amplitude_m: five, duration_s: 1}\n"
         "controllers:\n  none: {}\n", 3, "signals.a.amplitude_m", "valid number"),
        ("study: s\nsignals:\n  a: {type: sine, frequency_hz: -2, amplitude_m: 0.005, duration_s: 1}\n"
         "controllers:\n  none: {}\n", 3, "signals.a.frequency_hz", "greater than 0"),
        ("study: s\nsignals:\n  a: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1}\n"
         "controllers:\n  mine: {type: lqg}\n", 5, "controllers.mine", "'lqg'"),
        ("study: s\nsignals:\n  a: {type: csv, path: missing.csv}\ncontrollers:\n  none: {}\n", 3,
         "signals.a.path", "file not found"),
        ("study: s\nsignals:\n  a: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1}\n"
         "controllers:\n  aem_ac: {q: 4, x0: [0, 0]}\n", 5, "controllers.aem_ac", "expected 4 values"),
        ("study: s\nsignals:\n  a: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1}\n"
         "controllers:\n  im: {nominal: {paper_table4: 6}}\n", 5, "controllers.im.nominal.paper_table4",
         "1, 2, 3 or 4"),
    ],
    ids=["unknown-key", "wrong-type", "negative-frequency", "unknown-controller", "missing-file",
         "x0-length", "table4-order"],
)
@pytest.mark.parametrize("command", ["run", "validate"])
def test_bad_config_exits_2_naming_file_line_field(tmp_path, body, line, field, words, command):
    cfg = write(tmp_path, body)
    res = invoke(command, cfg, *(["--out", tmp_path / "out"] if command == "run" else []))
    assert res.exit_code == 2
    assert f"{cfg}:{line}: {field}: " in res.output
    assert words in res.output
    assert "Traceback" not in res.output
    assert not (tmp_path / "out").exists()


def test_every_problem_reported_at_once(tmp_path):
    cfg = write(tmp_path, """\
        study: s
        signals:
          a: {type: sine, frequency_hz: -2, amplitude_m: 0.005, duration_s: 1}
        controllers:
          none: {}
          im: {spacin: 2}
        extra: 1
        """)
    res = invoke("validate", cfg)
    assert res.exit_code == 2
    for where in [f"{cfg}:3: signals.a.frequency_hz", f"{cfg}:6: controllers.im.spacin", f"{cfg}:7: extra"]:
        assert where in res.output
    assert "3 problems" in res.output


def test_yaml_scalars_are_read_strictly(tmp_path):
    # PyYAML reads 1e-4 as a string and "no" as False; rths reads a float and a string
    cfg = write(tmp_path, """\
        study: s
        signals:
          a: {type: sine, frequency_hz: 2, amplitude_m: 5e-3, duration_s: 1}
        controllers:
          aem_ac: {R: 1e-4}
        save_histories: no
        """)
    res = invoke("validate", cfg)
    assert res.exit_code == 2
    assert f"{cfg}:6: save_histories: " in res.output and "'no'" in res.output


def test_duplicate_key_is_an_error(tmp_path):
    cfg = write(tmp_path, "study: s\nstudy: t\nsignals: {}\ncontrollers: {}\n")
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and f"{cfg}:2: study: duplicate key" in res.output


def test_set_override_and_its_errors(tmp_path):
    cfg = write(tmp_path, SMALL)
    res = invoke("validate", cfg, "--set", "sweep.controllers.proposed.kp=[1, 2, 3]")
    assert res.exit_code == 0, res.output
    # 2 signals x (none + im + 3 proposed) = 10 runs
    assert "10 runs" in res.output
    res = invoke("validate", cfg, "--set", "sample_rate_hz=-5")
    assert res.exit_code == 2 and "(--set): sample_rate_hz" in res.output


def test_rerun_resumes_without_recomputing(tmp_path, monkeypatch):
    cfg = write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    first = pd.read_parquet(out / "small" / "indicators.parquet")
    assert len(first) == 8  # 2 signals x (none, im, proposed at 2 kp)
    # kp applies to proposed only: the other rows have no value on that axis
    assert first.loc[first.controller == "none", "controllers.proposed.kp"].isna().all()
    assert sorted(first.loc[first.controller == "proposed", "controllers.proposed.kp"]) == [1, 1, 2, 2]

    def boom(*a, **k):
        raise AssertionError("a finished run was recomputed")

    monkeypatch.setattr(execute_mod, "prepare_run", boom)
    res = invoke("run", cfg, "--out", out, "-q")
    assert res.exit_code == 0, res.output
    second = pd.read_parquet(out / "small" / "indicators.parquet")
    pd.testing.assert_frame_equal(first, second)


def test_interrupted_sweep_computes_only_missing_runs(tmp_path, monkeypatch):
    cfg = write(tmp_path, SMALL)
    out = tmp_path / "out"
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    full = pd.read_parquet(out / "small" / "indicators.parquet")
    runs_dir = out / "small" / "runs"
    lost = sorted(runs_dir.glob("*.json"))[:3]
    for f in lost:
        f.unlink()
    calls = []
    real = execute_mod.prepare_run
    monkeypatch.setattr(execute_mod, "prepare_run", lambda run, *a: calls.append(run["run_id"]) or real(run, *a))
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    assert sorted(calls) == sorted(f.stem for f in lost)
    again = pd.read_parquet(out / "small" / "indicators.parquet")
    cols = [c for c in full.columns if c not in MEASUREMENT_COLUMNS]
    pd.testing.assert_frame_equal(full[cols], again[cols])


def test_jobs_1_and_2_give_identical_tables(tmp_path):
    cfg = write(tmp_path, SMALL)
    assert invoke("run", cfg, "--out", tmp_path / "j1", "--jobs", "1", "-q").exit_code == 0
    res = invoke("run", cfg, "--out", tmp_path / "j2", "--jobs", "2", "-q")
    assert res.exit_code == 0, res.output
    a = pd.read_parquet(tmp_path / "j1" / "small" / "indicators.parquet")
    b = pd.read_parquet(tmp_path / "j2" / "small" / "indicators.parquet")
    cols = [c for c in a.columns if c not in MEASUREMENT_COLUMNS]  # timings are measurements
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)


def test_diverging_run_is_a_row_not_a_crash(tmp_path):
    cfg = write(tmp_path, UNSTABLE_STUDY)
    res = invoke("run", cfg, "--out", tmp_path / "out")
    assert res.exit_code == 1, res.output  # a run not ok: the command says so (the others still ran)
    df = pd.read_parquet(tmp_path / "out" / "unstable" / "indicators.parquet").set_index("controller")
    assert df.loc["im", "status"] == "ok"
    assert df.loc["proposed", "status"] == "diverged"
    assert 0 < df.loc["proposed", "fail_time_s"] < 3.0
    assert pd.isna(df.loc["proposed", "j2_nrms_pct"])


def test_save_histories_writes_time_histories(tmp_path):
    cfg = write(tmp_path, """\
        study: hist
        save_histories: true
        signals:
          sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
        controllers:
          aem_ac: {q: 3}
        """)
    assert invoke("run", cfg, "--out", tmp_path / "out", "-q").exit_code == 0
    df = pd.read_parquet(tmp_path / "out" / "hist" / "indicators.parquet")
    h = pd.read_parquet(tmp_path / "out" / "hist" / "histories" / f"{df.run_id[0]}.parquet")
    assert list(h.columns) == ["t_s", "d_m", "dc_m", "dm_m", "force_n", "dff_m", "da_m", "dfb_m",
                               "xhat_1", "xhat_2", "xhat_3"]
    assert len(h) == 512 and h["t_s"].iloc[1] == pytest.approx(1 / 1024)
    assert h["xhat_1"].abs().max() > 0


def test_csv_signal_relative_to_config(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "d.csv").write_text("time_s,disp_m\n0,0\n0.5,0.002\n1.0,0\n")
    cfg = write(tmp_path, """\
        study: csvsig
        signals:
          tri: {type: csv, path: data/d.csv}
        controllers:
          none: {}
        """)
    assert invoke("run", cfg, "--out", tmp_path / "out", "-q").exit_code == 0
    df = pd.read_parquet(tmp_path / "out" / "csvsig" / "indicators.parquet")
    assert df.status[0] == "ok" and df.j2_nrms_pct[0] > 0


def test_run_id_names_the_configured_run_and_params_what_it_computes(tmp_path):
    from rths.study import load_study

    cfg = write(tmp_path, SMALL)
    a = load_study(cfg).runs
    b = load_study(cfg).runs
    assert [r["run_id"] for r in a] == [r["run_id"] for r in b] and len({r["run_id"] for r in a}) == len(a)
    # a plant constant moves every run's parameters, no run's identity
    c = load_study(cfg, ["plant.actuator.m=81"]).runs
    assert [r["run_id"] for r in c] == [r["run_id"] for r in a]
    assert all(x["params"] != y["params"] for x, y in zip(a, c))
    assert all(y["params"]["plant"]["actuator"]["m"] == 81 for y in c)


def test_histories_of_selected_cases_only(tmp_path):
    cfg = write(tmp_path, """\
        study: some
        save_histories: [b]
        signals:
          a: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
          b: {type: sine, frequency_hz: 1.0, amplitude_m: 0.005, duration_s: 0.5}
        controllers:
          im: {}
        """)
    assert invoke("run", cfg, "--out", tmp_path / "out", "-q").exit_code == 0
    df = pd.read_parquet(tmp_path / "out" / "some" / "indicators.parquet").set_index("signal")
    hist = tmp_path / "out" / "some" / "histories"
    assert (hist / f"{df.loc['b', 'run_id']}.parquet").is_file()
    assert not (hist / f"{df.loc['a', 'run_id']}.parquet").exists()


def test_tracking_error_bound_ends_an_oscillating_run(tmp_path):
    # Table 5's K_p 1.0, K_I 0.5 on a raw sum oscillates inside the stroke; an error bound stops it
    cfg = write(tmp_path, """\
        study: osc
        plant: {error_limit: 0.002}
        signals:
          sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 20, ramp_s: 0.5}
        controllers:
          proposed: {spacing: 5, integral: raw, kp: 1.0, ki: 0.5}
          im: {}
        """)
    assert invoke("run", cfg, "--out", tmp_path / "out", "-q").exit_code == 1  # the diverged run
    df = pd.read_parquet(tmp_path / "out" / "osc" / "indicators.parquet").set_index("controller")
    assert df.loc["proposed", "status"] == "diverged" and "error_limit" in df.loc["proposed", "message"]
    assert 0 < df.loc["proposed", "fail_time_s"] < 20 and df.loc["im", "status"] == "ok"


# ----------------------------------------------------------------------------------------------
# what `rths run` prints off a terminal, and --format csv | json

SHOWN = ["run_id", "study", "signal", "controller", "controllers.proposed.kp", "status", "j1_delay_ms",
         "j2_nrms_pct", "j3_peak_pct"]


@pytest.fixture(scope="module")
def small_runs(tmp_path_factory):
    """SMALL (8 runs, a sweep axis: a table 86 characters wide) run once, to print again."""
    base = tmp_path_factory.mktemp("small_runs")
    cfg = write(base, SMALL)
    res = invoke("run", cfg, "--out", base / "out", "-q")
    assert res.exit_code == 0, res.output
    return cfg, base / "out"


def test_off_a_terminal_the_table_is_whole(small_runs):
    cfg, out = small_runs
    res = invoke("run", cfg, "--out", out)  # CliRunner's stdout is not a terminal
    assert res.exit_code == 0, res.output
    assert "…" not in res.output  # rich's ellipsis of a cropped cell
    table = [line for line in res.stdout.splitlines() if line.startswith("┃ signal")]
    assert len(table) == 1
    heads = [h.strip() for h in table[0].strip("┃").split("┃")]
    assert heads == ["signal", "controller", "controllers.proposed.kp", "status", "J1 [ms]", "J2 [%]", "J3 [%]"]
    assert len(table[0]) > 80  # wider than the 80 columns it was cut to
    df = pd.read_parquet(out / "small" / "indicators.parquet")
    for v in df["j3_peak_pct"]:  # the last column, every row, to the digits the table shows
        assert f" {v:.3f} " in res.stdout
    assert res.stdout.rstrip("\n").splitlines()[-1] == \
        "small: 8 runs: 8 reused, 0 computed, 0 recomputed (stale), 0 failed"


def test_format_csv_is_the_table_rows_with_every_digit(small_runs):
    import io

    cfg, out = small_runs
    res = invoke("run", cfg, "--out", out, "--format", "csv")
    assert res.exit_code == 0, res.output
    exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}  # pandas 3's default
    got = pd.read_csv(io.StringIO(res.stdout), dtype={"run_id": str}, **exact)
    want = pd.read_parquet(out / "small" / "indicators.parquet")
    assert list(got.columns) == SHOWN
    pd.testing.assert_frame_equal(got, want[SHOWN], check_dtype=False)  # every row, every bit of every float
    # stdout is the CSV alone: the progress, the summaries and the last line are on stderr
    assert "8 runs: 8 reused" in res.stderr and "mean (standard deviation)" in res.stderr
    assert "reused" not in res.stdout


def test_format_json_is_the_same_rows(small_runs):
    cfg, out = small_runs
    res = invoke("run", cfg, "--out", out, "--format", "json", "-q")
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)
    want = pd.read_parquet(out / "small" / "indicators.parquet")[SHOWN]
    assert len(rows) == len(want) == 8 and all(list(r) == SHOWN for r in rows)
    for r, (_, w) in zip(rows, want.iterrows()):
        for c in SHOWN:
            assert (r[c] is None) if pd.isna(w[c]) else r[c] == w[c], (c, r[c], w[c])
    assert invoke("run", cfg, "--out", out, "--format", "xml").exit_code == 2


def test_data_output_of_several_tables_is_one_table_of_their_columns():
    import io

    from rths.commands.output import DataOutput

    data = DataOutput("csv")
    data.add(pd.DataFrame({"study": ["a"], "j2_nrms_pct": [1.5]}))
    data.add(pd.DataFrame({"study": ["b"], "kp": [2.0], "j2_nrms_pct": [float("nan")]}))
    buf = io.StringIO()
    data.emit(buf)
    assert buf.getvalue() == "study,j2_nrms_pct,kp\na,1.5,\nb,,2.0\n"
