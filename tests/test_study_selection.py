"""Choosing and cutting the studies of a multi-study file from the command line: ``--study``
(with the studies a selected one reads from), study-scoped ``--set``, ``--only``, and their
errors (rths.study.select)."""

import re

import pandas as pd
from helpers import invoke, write

from rths.study import load_studies

# ident (identify) <- use reads it; plain reads nothing
MULTI = """\
defaults: {sample_rate_hz: 1024}
studies:
  - study: ident
    kind: identify
    identification:
      signal: {type: chirp, f0_hz: 0.5, f1_hz: 10.0, amplitude_m: 0.005, duration_s: 2}
      orders: [2]
      delay_test: {frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1}
  - study: plain
    signals:
      sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}
    controllers:
      none: {}
      im: {nominal: {paper_table4: 2}}
      proposed: {}
    sweep:
      controllers.proposed.kp: [1.0, 2.0]
  - study: use
    signals:
      sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
      chirp: {type: chirp, f0_hz: 0.5, f1_hz: 5.0, amplitude_m: 0.005, duration_s: 0.5}
    controllers:
      none: {}
      im: {nominal: {from: "study:ident", order: 2}}
"""


def counts(output):
    """{study: runs} from `rths validate`'s lines."""
    out = {}
    for line in output.splitlines():
        if ": study '" in line and " is valid: " in line:
            name = line.split(": study '", 1)[1].split("'", 1)[0]
            out[name] = int(line.split(" is valid: ", 1)[1].split(" runs", 1)[0])
        elif ": identification study '" in line:
            out[line.split(": identification study '", 1)[1].split("'", 1)[0]] = "identify"
    return out


def test_study_selects_and_runs_what_it_reads_from_first(tmp_path):
    cfg = write(tmp_path, MULTI)
    res = invoke("validate", cfg, "--study", "plain")
    assert res.exit_code == 0, res.output
    assert counts(res.output) == {"plain": 4} and "too" not in res.output
    res = invoke("validate", cfg, "--study", "use")
    assert res.exit_code == 0, res.output
    assert counts(res.output) == {"ident": "identify", "use": 4}
    assert "use reads ident: validating it too" in res.output
    out = tmp_path / "out"
    res = invoke("run", cfg, "--study", "use", "--out", out, "-q")
    assert res.exit_code == 0, res.output
    assert "use reads ident: running it too" in res.output
    assert sorted(p.name for p in out.iterdir()) == ["ident", "use"]  # plain not run
    assert len(pd.read_parquet(out / "use" / "indicators.parquet")) == 4
    # resumable as usual: the same command reuses every stored run of the study
    res = invoke("run", cfg, "--study", "use", "--out", out, "-q")
    assert res.exit_code == 0, res.output
    assert "use: 4 runs: 4 reused, 0 computed" in res.output


def test_unknown_study_lists_the_file_s_studies_and_runs_nothing(tmp_path):
    cfg = write(tmp_path, MULTI)
    for command in ("run", "validate"):
        res = invoke(command, cfg, "--study", "usr", *(["--out", tmp_path / "out"] if command == "run" else []))
        assert res.exit_code == 2, res.output
        assert f"--study 'usr': no study named 'usr' in {cfg} (has: ident, plain, use); did you mean 'use'?" \
            in res.output
        assert "Traceback" not in res.output and "is valid" not in res.output
    assert not (tmp_path / "out").exists()


def test_set_with_a_study_prefix_touches_that_study_only(tmp_path):
    cfg = write(tmp_path, MULTI)
    res = invoke("validate", cfg, "--set", "plain.sweep.controllers.proposed.kp=[1, 2, 3]")
    assert res.exit_code == 0, res.output
    assert counts(res.output) == {"ident": "identify", "plain": 5, "use": 4}
    res = invoke("validate", cfg, "--set", "use.signals.sine.duration_s=0.25", "--set", "sample_rate_hz=2048")
    assert res.exit_code == 0, res.output
    ident, plain, use = load_studies(cfg, ["use.signals.sine.duration_s=0.25", "sample_rate_hz=2048"])
    assert use.config.signals["sine"].duration_s == 0.25 and plain.config.signals["sine"].duration_s == 1.0
    assert {s.config.sample_rate_hz for s in (ident, plain, use)} == {2048}  # a plain key: every study
    # a scoped value is checked in its study (plain has no chirp: a chirp made of one key is no signal)
    res = invoke("validate", cfg, "--set", "plain.signals.chirp.f0_hz=-1")
    assert res.exit_code == 2 and f"{cfg} (--set, study plain): signals.chirp" in res.output
    # a scoped override of a study that is not run is an error, not ignored
    res = invoke("validate", cfg, "--study", "plain", "--set", "use.seed=3")
    assert res.exit_code == 2
    assert "--set 'use.seed=3': study 'use' is not selected (--study plain)" in res.output


AMBIGUOUS = """\
studies:
  - study: plant
    signals: {sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}}
    controllers: {none: {}, im: {}}
  - study: other
    signals: {sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}}
    controllers: {none: {}}
"""


def test_a_study_named_like_a_config_key_is_an_error_with_the_explicit_spellings(tmp_path):
    cfg = write(tmp_path, AMBIGUOUS)
    res = invoke("validate", cfg, "--set", "plant.actuator.m=70")
    assert res.exit_code == 2
    assert ("--set 'plant.actuator.m=70': ambiguous: 'plant' is both a study of this file and a config key; "
            "write studies.plant.actuator.m (study 'plant' only) or studies.*.plant.actuator.m (every study)") \
        in res.output
    one, every = load_studies(cfg, ["studies.plant.seed=5", "studies.*.plant.actuator.m=70"])
    assert one.config.seed == 5 and every.config.seed != 5
    assert one.config.plant.actuator.m == every.config.plant.actuator.m == 70
    res = invoke("validate", cfg, "--set", "studies.plnt.seed=5")
    assert res.exit_code == 2 and "found 'plnt'; did you mean 'plant'?" in res.output


def test_only_keeps_the_named_entries_and_the_run_count_drops(tmp_path):
    cfg = write(tmp_path, MULTI)
    res = invoke("validate", cfg, "--only", "plain.controllers=none,im")
    assert res.exit_code == 0, res.output
    # the sweep over the cut controller goes with it, and says so
    assert counts(res.output) == {"ident": "identify", "plain": 2, "use": 4}
    assert "sweep.controllers.proposed.kp dropped" in res.output
    # a plain key cuts every study that has the mapping; use then reads nothing of ident
    res = invoke("validate", cfg, "--study", "use", "--only", "controllers=none")
    assert res.exit_code == 0, res.output
    assert counts(res.output) == {"use": 2} and "too" not in res.output
    # a mapping replaced whole by --set (YAML flow), then cut
    res = invoke("validate", cfg, "--study", "plain", "--set",
                 "plain.signals={a: {type: sine, frequency_hz: 1, amplitude_m: 0.001, duration_s: 0.5}, "
                 "b: {type: sine, frequency_hz: 3, amplitude_m: 0.001, duration_s: 0.5}}",
                 "--only", "plain.signals=b", "--only", "plain.controllers=none")
    assert res.exit_code == 0, res.output
    assert counts(res.output) == {"plain": 1}


def test_only_an_unknown_entry_names_the_key_and_lists_the_entries(tmp_path):
    cfg = write(tmp_path, MULTI)
    res = invoke("validate", cfg, "--only", "use.controllers=imm")
    assert res.exit_code == 2
    assert ("--only 'use.controllers=imm': study use: controllers has no entry 'imm' (has: none, im); "
            "did you mean 'im'?") in res.output
    res = invoke("validate", cfg, "--only", "vrths.records=el_centro")
    assert res.exit_code == 2 and "no study has vrths.records" in res.output


def test_an_override_that_breaks_a_study_is_a_located_error(tmp_path):
    cfg = write(tmp_path, MULTI)
    out = tmp_path / "out"
    # the file's sine replaced by the command line's: its problem is the command line's, not line 20's
    res = invoke("run", cfg, "--out", out, "--set",
                 "use.signals={sine: {type: sine, frequency_hz: -2, amplitude_m: 0.005, duration_s: 1}}")
    assert res.exit_code == 2
    assert f"{cfg} (--set, study use): signals.sine.frequency_hz: Input should be greater than 0" in res.output
    assert re.search(re.escape(str(cfg)) + r":\d", res.output) is None and "nothing was run" in res.output
    assert not out.exists()


def test_benchmark_validates_one_controller_on_one_record():
    res = invoke("validate", "example:benchmark/silva2020", "--study", "benchmark",
                 "--only", "benchmark.controllers=im", "--only", "benchmark.vrths.records=el_centro")
    assert res.exit_code == 0, res.output
    assert "benchmark reads benchmark_identification: validating it too" in res.output
    # 1 controller x 1 record x 4 cases x 2 profiles x 21 trials
    assert counts(res.output)["benchmark"] == 168
