"""Checks that belong at validation: every bad input is a config error naming the file, the
line and the field, with exit 2 from `rths validate`, before any run starts."""

import textwrap

import pytest
from helpers import invoke, write

from rths.errors import ConfigError
from rths.study import load_study
from rths.study.expand import MAX_RUNS, noise_seed

OK = """\
study: v
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}
controllers:
  im: {}
  proposed: {kp: 2.0}
"""


def validate(path, *extra):
    return invoke("validate", path, *extra)


def issues_of(path, *overrides):
    with pytest.raises(ConfigError) as exc:
        load_study(path, list(overrides))
    return exc.value.issues


@pytest.mark.parametrize("key, value, field", [
    ("controllers.proposed.kp", ".nan", "controllers.proposed.kp"),
    ("controllers.proposed.ki", ".inf", "controllers.proposed.ki"),
    ("sample_rate_hz", ".inf", "sample_rate_hz"),
    ("signals.sine.duration_s", "-.inf", "signals.sine.duration_s"),
    ("plant.actuator.m", ".nan", "plant.actuator.m"),
    ("plant.stroke_limit", ".inf", "plant.stroke_limit"),
])
def test_nan_and_inf_are_refused_where_a_number_is_meant(tmp_path, key, value, field):
    cfg = write(tmp_path, OK)
    res = validate(cfg, "--set", f"{key}={value}")
    assert res.exit_code == 2 and field in res.output and "finite" in res.output, res.output
    # and in the file itself, with its line
    text = OK.replace("kp: 2.0}", f"kp: 2.0, ki: {value}}}") if key.endswith(".ki") else None
    if text:
        res = validate(write(tmp_path, text, "f.yaml"))
        assert res.exit_code == 2 and f"{tmp_path / 'f.yaml'}:6: controllers.proposed.ki" in res.output


def test_a_sweep_whose_product_is_absurd_fails_before_it_is_expanded(tmp_path):
    cfg = write(tmp_path, OK + textwrap.dedent("""\
        sweep:
          controllers.proposed.kp: {start: 0, stop: 99.999, step: 0.001}
          controllers.proposed.ki: {start: 0, stop: 99.999, step: 0.001}
          plant.actuator.m: {start: 50, stop: 149, step: 1}
        """))
    import time

    t0 = time.perf_counter()
    res = validate(cfg)
    assert res.exit_code == 2 and f"expected at most {MAX_RUNS}" in res.output, res.output
    assert f"{cfg}:7: sweep" in res.output
    assert time.perf_counter() - t0 < 5.0  # each range is allowed; their product is refused at once


@pytest.mark.parametrize("over, what", [
    ("signals.sine.duration_s=1e7", "ticks per run"),
    ("sample_rate_hz=1e9", "ticks per run"),
])
def test_a_run_too_long_to_hold_in_memory_is_refused(tmp_path, over, what):
    res = validate(write(tmp_path, OK), "--set", over)
    assert res.exit_code == 2 and what in res.output and "signals.sine" in res.output, res.output


@pytest.mark.parametrize("window, message", [
    ("{start_s: 2.0}", "after the end of 'sine'"),
    ("{start_s: 0.5, end_s: 3.0}", "beyond the end of 'sine'"),
    ("{start_s: 0.999, end_s: 1.0}", "fewer than 2 samples"),
])
def test_an_evaluation_window_beyond_the_signal_is_refused(tmp_path, window, message):
    cfg = write(tmp_path, OK + f"indicators:\n  window: {window}\n")
    res = validate(cfg)
    assert res.exit_code == 2 and message in res.output and f"{cfg}:8: indicators.window" in res.output, res.output


def test_a_window_inside_a_vrths_record_and_beyond_it(tmp_path):
    text = """\
        study: vw
        vrths:
          records:
            syn: {type: synthetic, seed: 1, duration_s: 2.0}
          pad_s: 1.0
        controllers:
          im: {}
        indicators:
          window: {start_s: 0.5, end_s: WINDOW_END}
        """
    assert validate(write(tmp_path, text.replace("WINDOW_END", "3.0"))).exit_code == 0  # 2 s + 1 s of padding
    res = validate(write(tmp_path, text.replace("WINDOW_END", "3.5")))
    assert res.exit_code == 2 and "beyond the end of 'syn@0.4g' (3 s)" in res.output, res.output


def test_qf_x0_without_x0_is_an_error(tmp_path):
    cfg = write(tmp_path, OK.replace("proposed: {kp: 2.0}", "proposed: {kp: 2.0, qf_x0: 14}"))
    res = validate(cfg)
    assert res.exit_code == 2 and "qf_x0" in res.output and "x0" in res.output
    assert validate(write(tmp_path, OK.replace("proposed: {kp: 2.0}", "proposed: {x0: paper_eq24, qf_x0: 14}"),
                          "ok.yaml")).exit_code == 0


@pytest.mark.parametrize("item, message", [
    ("kp", "expected dotted.key=value"),
    ("=3", "expected a dotted key"),
    ("controllers..kp=1", "expected a dotted key"),
    ("sweep.=1", "expected a dotted key"),
    ("sweep=1", "sweep"),
    ("controllers.proposed.kp=[1, 2", "yaml"),
    ("controllers.proposed.kp=!!python/object:os.system x", "unsupported tag"),
    ("controllers.proposed.kp=\x07", "control character"),
    ("controllers.proposed.kp=.nan", "finite"),
])
def test_every_malformed_set_is_named(tmp_path, item, message):
    res = validate(write(tmp_path, OK), "--set", item)
    assert res.exit_code == 2 and message in res.output and "--set" in res.output, res.output


@pytest.mark.parametrize("content, message", [
    ("study: v\n".encode("utf-16"), "UTF-16"),
    (b"study: v\nsignals: \xff\xfe\n", "not UTF-8"),
    (b"study: v\x00\n", "NUL"),
    (b"study: v\ndescription: a\x1bb\n", "control character U+001B"),
    (("a: " + "[" * 200 + "]" * 200).encode(), "nesting deeper"),
    ("\n".join([f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 10) + "]" if i else
                "l0: &l0 [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]" for i in range(7)]).encode(), "aliases expand"),
    (b"study: !!python/object/apply:os.system [echo]\n", "unsupported tag"),
    (b"study: !custom v\n", "unsupported tag"),
    (b"study: v\n1: x\n", "expected a text key"),
    (b"- a\n- b\n", "expected a mapping"),
])
def test_malformed_config_files(tmp_path, content, message):
    cfg = tmp_path / "bad.yaml"
    cfg.write_bytes(content)
    res = validate(cfg)
    assert res.exit_code == 2 and message in res.output and str(cfg) in res.output, res.output
    assert "Traceback" not in res.output


def test_a_folder_or_missing_file_as_config(tmp_path):
    assert "expected a YAML file, found a folder" in validate(tmp_path).output
    assert "config file not found" in validate(tmp_path / "nope.yaml").output


def test_validate_counts_what_the_table_will_hold(tmp_path):
    cfg = write(tmp_path, OK + "sweep:\n  controllers.proposed.kp: [1, 2, 3]\n")
    res = validate(cfg)
    assert res.exit_code == 0 and " 4 runs " in res.output  # im once, proposed at three gains
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    import pandas as pd

    assert len(pd.read_parquet(tmp_path / "out" / "v" / "indicators.parquet")) == 4


NOISY = """\
study: noisy
seed: 11
plant:
  sensor_noise: {displacement_rms_m: 1.0e-5}
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}
controllers:
  im: {}
  proposed: {}
perturb:
  samples: 3
  params:
    plant.actuator.m: {dist: normal, rel_std: 0.01}
"""


def test_noise_seeds_derive_from_the_study_seed_and_the_sample(tmp_path):
    runs = load_study(write(tmp_path, NOISY)).runs
    seeds = {}
    for r in runs:
        seeds.setdefault(r["params"]["seed"], set()).add(r["params"]["plant"]["sensor_noise"]["seed"])
    assert len(seeds) == 3 and all(len(v) == 1 for v in seeds.values())  # both controllers see the same noise
    per_sample = [next(iter(v)) for v in seeds.values()]
    assert len(set(per_sample)) == 3  # ... and every sample its own
    assert per_sample == [noise_seed(11, s) for s in seeds]
    other = load_study(write(tmp_path, NOISY.replace("seed: 11", "seed: 12"), "o.yaml")).runs
    assert {r["params"]["plant"]["sensor_noise"]["seed"] for r in other}.isdisjoint(per_sample)
    seeded = NOISY.replace("displacement_rms_m: 1.0e-5", "displacement_rms_m: 1.0e-5, seed: 5")
    fixed = load_study(write(tmp_path, seeded, "f.yaml")).runs
    assert {r["params"]["plant"]["sensor_noise"]["seed"] for r in fixed} == {5}


def test_noisy_runs_of_two_samples_see_different_noise(tmp_path):
    cfg = write(tmp_path, NOISY.replace("rel_std: 0.01", "rel_std: 0.0"))
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 0, res.output
    import pandas as pd

    df = pd.read_parquet(tmp_path / "out" / "noisy" / "indicators.parquet")
    im = df[df.controller == "im"]
    # the same plant (rel_std 0) in every sample: only the noise differs, so J2 does too
    assert im["plant.actuator.m"].nunique() == 1 and im["j2_nrms_pct"].nunique() == 3
