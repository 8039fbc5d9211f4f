"""Every crash named: configs that used to reach the loader's catch-all ("rths could not check this
config (...); please report it", no file, line or field), escape with a traceback, or get a wrong
or leaky message. Each is now `FILE:LINE: field: message` from `rths validate FILE` with exit 2,
at its cause. The catch-all is off here (``RTHS_NO_CATCH_ALL=1``): an internal error would fail
the test with its traceback (CliRunner keeps it in ``res.exception``; the exit code is then 1)."""

import re
import shutil
import textwrap

import pytest
from helpers import DOC_EXAMPLES, invoke, write

from rths.errors import ConfigError
from rths.study import load_studies, load_study
from rths.study.locations import CATCH_ALL_SWITCH, INTERNAL_ERROR

pytestmark = pytest.mark.usefixtures("no_catch_all")  # tests/conftest.py

SINE = "{type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}"


def refused(path, *extra):
    """`rths validate PATH ...`: exit 2 with rths's own messages; their lines."""
    res = invoke("validate", path, *extra)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception  # no internal error
    assert res.exit_code == 2, res.output
    assert INTERNAL_ERROR not in res.output and "Traceback" not in res.output, res.output
    return [ln for ln in res.output.splitlines() if not ln.endswith("nothing was run")]


def issues_of(path, *overrides, **kw):
    with pytest.raises(ConfigError) as exc:
        load_studies(path, list(overrides), **kw)
    return [f"{loc}: {msg}" for loc, msg in exc.value.issues]


# ----------------------------------------------------------------------------------------------
# overflows: a validation bound or a guard before the arithmetic


@pytest.mark.parametrize("q, found", [("1000000000000000000000000000000", "found 1000000000000000000000000000000"),
                                      ("1e30", "found 1e+30"), ("100000000", "found 100000000")])
def test_q_beyond_any_integer_beside_a_cross_study_reference(tmp_path, q, found):
    # the placeholder for study:ident's x0 had q entries: [0.0] * 10^30 (OverflowError), 10^8 (800 MB)
    cfg = write(tmp_path, f"""\
        studies:
          - {{study: ident, kind: identify}}
          - study: use
            signals: {{sine: {SINE}}}
            controllers:
              proposed: {{x0: {{from: "study:ident"}}, q: {q}}}
              kf_adc: {{theta0: {{from: "study:ident"}}, q: {q}}}
        """)
    out = refused(cfg)
    assert any(ln.startswith(f"{cfg}:6: controllers.proposed.q: ") and found in ln for ln in out), out
    assert any(ln.startswith(f"{cfg}:7: controllers.kf_adc.q: ") and found in ln for ln in out), out
    assert len(out) == 2, out


def test_a_sample_rate_of_1e308(tmp_path):
    # 10 s x 1e308 Hz is inf ticks: round(inf) raised OverflowError in the window check and the run's length
    cfg = write(tmp_path, """\
        study: fast
        sample_rate_hz: 1e308
        signals:
          sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 10.0}
        controllers: {none: {}}
        """)
    assert refused(cfg) == [f"{cfg}:4: signals.sine: 10 s at 1e+308 Hz is more ticks than a number can hold; "
                            f"expected at most 20000000 ticks per run (shorten duration_s or lower sample_rate_hz)"]


def test_an_identification_at_1e308_hz(tmp_path):
    # validated without a word; `rths identify` would then ask for inf samples
    cfg = write(tmp_path, "study: i\nkind: identify\nsample_rate_hz: 1e308\n"
                          "identification: {delay_test: {duration_s: 2}}\n")
    assert refused(cfg) == [
        f"{cfg}:3: identification.signal: 60 s at 1e+308 Hz is inf ticks; expected at most 20000000 (shorten "
        f"duration_s or lower sample_rate_hz)",
        f"{cfg}:4: identification.delay_test: 2 s at 1e+308 Hz is inf ticks; expected at most 20000000 (shorten "
        f"duration_s or lower sample_rate_hz)"]


def test_a_record_duration_of_1e308(tmp_path):
    cfg = write(tmp_path, """\
        study: long
        controllers: {none: {}}
        vrths:
          records: {s: {type: synthetic, seed: 1, duration_s: 1.0}}
          duration_s: 1.0e308
          pad_s: 1.0e308
        """)
    out = refused(cfg)
    assert out == [f"{cfg}:4: vrths.records.s: inf s at 1024 Hz is more ticks than a number can hold; expected at "
                   f"most 20000000 ticks per run (shorten duration_s or lower sample_rate_hz)"], out


@pytest.mark.parametrize("spec", ["{start: -1e308, stop: 1e308, step: 1e300}", "{start: 0, stop: 1, step: 5e-324}",
                                  "{start: 0, stop: 1e308, step: 1e-308}"])
def test_a_sweep_range_to_1e308(tmp_path, spec):
    # (stop - start) / step is inf: int(floor(inf)) raised OverflowError
    cfg = write(tmp_path, f"""\
        study: sw
        signals: {{sine: {SINE}}}
        controllers: {{none: {{}}}}
        sweep:
          plant.actuator.m: {spec}
        """)
    out = refused(cfg)
    assert len(out) == 1 and out[0].startswith(f"{cfg}:5: sweep.plant.actuator.m: the range from ") \
        and out[0].endswith("values; expected at most 100000"), out


def test_a_sweep_range_between_the_float_limits_has_its_three_values(tmp_path):
    cfg = write(tmp_path, f"""\
        study: sw
        signals: {{sine: {SINE}}}
        controllers: {{none: {{}}}}
        sweep:
          controllers.none.x: {{start: 1.0e308, stop: -1.0e308, step: -1.0e308}}
        """)
    from rths.sweep import expand_values

    assert expand_values("k", {"start": 1e308, "stop": -1e308, "step": -1e308}) == [1e308, 0.0, -1e308]
    assert f"{cfg}:5: controllers.none.x" in " ".join(issues_of(cfg))  # swept values: at the sweep's line


@pytest.mark.parametrize("record, line", [
    ("{type: synthetic, seed: 1, duration_s: 3.8e-106}",
     "vrths.records.s.dt: expected a step shorter than duration_s = 3.8e-106 s (dt defaults to 0.005 s), found 0.005"),
    ("{type: synthetic, seed: 1, duration_s: 1.0, dt: 3.8e-106}",
     "vrths.records.s: duration_s / dt = 1 / 3.8e-106 is 2.63e+105 samples; expected at most 1000000"),
])
def test_a_synthetic_record_of_3_8e_106_s(tmp_path, record, line):
    # the default dt was not checked against duration_s: synthetic_record raised ValueError at expansion
    cfg = write(tmp_path, f"""\
        study: syn
        controllers: {{none: {{}}}}
        vrths:
          records:
            s: {record}
        """)
    out = refused(cfg)
    assert len(out) == 1 and out[0].startswith(f"{cfg}:5: {line}"), out


@pytest.mark.parametrize("key, value, bound", [("omega_g", "1e308", "1000000"), ("zeta_g", "1e300", "1000"),
                                               ("pga_g", "1e308", "100")])
def test_a_synthetic_ground_filter_beyond_the_floats(tmp_path, key, value, bound):
    # omega_g ** 2 raised OverflowError in synthetic_record (the record's length is read at expansion)
    cfg = write(tmp_path, f"""\
        study: syn
        controllers: {{none: {{}}}}
        vrths:
          records:
            s: {{type: synthetic, seed: 1, duration_s: 1.0, {key}: {value}}}
        """)
    assert refused(cfg) == [f"{cfg}:5: vrths.records.s.{key}: Input should be less than or equal to {bound} "
                            f"(found {float(value)!r})"]


def test_perturbation_and_sensitivity_ranges_beyond_the_floats(tmp_path):
    # numpy's uniform(7.5e307, inf) raised OverflowError; SALib "Bounds are not legal" (ValueError)
    cfg = write(tmp_path, f"""\
        study: pt
        signals: {{sine: {SINE}}}
        controllers: {{none: {{}}}}
        plant: {{actuator: {{m: 1.5e308}}}}
        perturb:
          samples: 2
          params:
            plant.actuator.m: {{dist: uniform, rel: 0.5}}
        """)
    assert refused(cfg) == [f"{cfg}:8: perturb.params.plant.actuator.m: the uniform distribution around 1.5e+308 "
                            f"has low 7.5e+307, high inf, high - low inf; expected finite numbers (a smaller rel)"]
    cfg = write(tmp_path, f"""\
        study: sens
        kind: sensitivity
        signals: {{sine: {SINE}}}
        controllers: {{none: {{}}}}
        plant: {{damper: {{i: 0}}}}
        sensitivity:
          samples: 4
          indicator: j2_nrms_pct
          params:
            plant.damper.i: {{rel: 0.2}}
        """, "s.yaml")
    out = refused(cfg)
    assert out == [f"{cfg}:10: sensitivity.params.plant.damper.i: the range 0 .. 0 (rel 0.2 of the configured 0) is "
                   f"empty; expected finite low < high (a parameter configured as 0 needs low and high)"], out


# ----------------------------------------------------------------------------------------------
# type checks


def test_study_names_that_are_lists(tmp_path):
    # two equal list names: {n for n in names if names.count(n) > 1} raised TypeError, a traceback, exit 1
    cfg = write(tmp_path, f"""\
        studies:
          - study: [a, b]
            signals: {{sine: {SINE}}}
            controllers: {{none: {{}}}}
          - study: [a, b]
            signals: {{sine: {SINE}}}
            controllers: {{none: {{}}}}
        """)
    assert refused(cfg) == [f"{cfg}:2: study: expected text (found a list ['a', 'b'])",
                            f"{cfg}:5: study: expected text (found a list ['a', 'b'])"]
    one = write(tmp_path, f"study: [a, b]\nsignals: {{sine: {SINE}}}\ncontrollers: {{none: {{}}}}\n", "one.yaml")
    assert refused(one, "--set", "seed=1") == [f"{one}:1: study: expected text (found a list ['a', 'b'])"]
    assert refused(cfg, "--study", "a") == [f"--study 'a': no study named 'a' in {cfg} (has: no named study)"]


def test_the_protocol_as_a_list(tmp_path):
    # PROTOCOL_DEFAULTS.get(["published"]) raised TypeError (unhashable) before the field's own check
    cfg = write(tmp_path, """\
        study: p
        plant: {model: silva2020}
        controllers: {none: {}}
        vrths:
          structure: {benchmark_case: 1}
          partition: silva2020
          protocol: [published]
          records: {el: {builtin: el_centro}}
        """)
    assert refused(cfg) == [f"{cfg}:7: vrths.protocol: expected 'published' or 'rths' (found a list ['published'])"]


def test_a_uniform_distribution_with_low_and_rel(tmp_path):
    # {low, rel} passed the form check, then None <= float raised TypeError
    cfg = write(tmp_path, f"""\
        study: d
        signals: {{sine: {SINE}}}
        controllers: {{none: {{}}}}
        perturb:
          samples: 2
          params:
            plant.damper.C: {{dist: uniform, low: 1, rel: 0.1}}
        """)
    assert refused(cfg) == [f"{cfg}:7: perturb.params.plant.damper.C: uniform: expected low and high, or rel"]


def test_a_folder_as_a_csv_signal_or_a_record(tmp_path):
    (tmp_path / "some_folder").mkdir()
    (tmp_path / "records.csv").mkdir()
    cfg = write(tmp_path, """\
        study: f
        signals:
          s: {type: csv, path: some_folder}
        controllers: {none: {}}
        vrths:
          records: {r: {type: file, path: records.csv}}
        """)
    out = refused(cfg)
    assert f"{cfg}:3: signals.s.path: {tmp_path / 'some_folder'}: expected a CSV file of time_s, displacement_m, " \
           f"found a folder" in out, out
    assert any(ln.startswith(f"{cfg}:6: vrths.records.r.path: record 'r': {tmp_path / 'records.csv'}: record file is "
                             f"a directory") for ln in out), out


def test_a_path_too_long_for_the_system(tmp_path):
    # stat() raised OSError (ENAMETOOLONG) in the identification reader
    long = "x" * 300
    cfg = write(tmp_path, f"""\
        study: r
        signals: {{sine: {SINE}}}
        controllers:
          im: {{nominal: {{from: {long}, order: 2}}}}
        """)
    out = refused(cfg)
    assert len(out) == 1 and out[0].startswith(f"{cfg}:4: controllers.im.nominal.from: {tmp_path / long}: cannot "
                                               f"read the results (File name too long)"), out


# ----------------------------------------------------------------------------------------------
# the size limit: the real problem named with it


def test_a_10_mb_config_names_its_bulk_with_its_size(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text(f"study: big\nsignals: {{sine: {SINE}}}\ncontrollers: {{none: {{}}}}\nsweep:\n"
                   "  controllers.none.x:\n" + "    - 0.001\n" * 1_000_000 + "seed: 1\n")
    size = big.stat().st_size
    assert refused(big) == [f"{big}: the file has {size} bytes ({size / 2**20:.1f} MiB); expected a config of at most "
                            f"4194304 bytes (4 MiB; a study is a few kB); `sweep:` (lines 4-1000005) holds 100 % of it"]
    data = tmp_path / "record.yaml"  # a data file given as the config
    data.write_text("time_s,accel_m_s2\n" + "0.01,0.5\n" * 1_200_000)
    out = refused(data)
    assert out[0].endswith("it does not begin as a YAML mapping of study settings (line 1: 'time_s,accel_m_s2'); "
                           "is it a data file?"), out
    wide = tmp_path / "utf16.yaml"
    wide.write_bytes(big.read_text().encode("utf-16"))
    out = refused(wide)
    assert len(out) == 2 and out[1] == f"{wide}:1: the file is UTF-16 text; expected UTF-8 (save it as UTF-8)", out


# ----------------------------------------------------------------------------------------------
# list elements: sweep and --set keys with integer parts

SENSORS = f"""\
study: lsw
signals: {{sine: {SINE}}}
controllers: {{none: {{}}}}
sensors:
  - {{type: converter, saturation: 3.8, quantum: 3.814697265625e-06}}
  - {{type: converter, saturation: 3.8, quantum: 3.814697265625e-06}}
  - {{type: band_limited_noise, displacement_power: 6.25e-14, force_power: 1.16e-3}}
"""


def test_a_sweep_of_a_list_element(tmp_path):
    cfg = write(tmp_path, SENSORS + "sweep:\n  sensors.2.enabled: [true, false]\n")
    study = load_study(cfg)
    assert study.config.axes == ["sensors.2.enabled"]  # the run's column, named by the dotted key
    assert [r["axes"] for r in study.runs] == [{"sensors.2.enabled": True}, {"sensors.2.enabled": False}]
    for run, enabled in zip(study.runs, (True, False)):
        kinds = [s["type"] for s in run["params"]["sensors"]]
        assert kinds == ["converter", "converter", "band_limited_noise"]  # the list stays a list of three
        assert run["params"]["sensors"][2]["enabled"] is enabled
    assert invoke("validate", cfg).exit_code == 0


def test_a_swept_list_element_reports_the_sweep_line_once(tmp_path):
    # before: "sensors: expected a list of sensor blocks" at the sensors line, and "Input should be a valid list"
    cfg = write(tmp_path, SENSORS + "sweep:\n  sensors.2.streams: [shared, nope]\n")
    assert refused(cfg) == [f"[sweep sensors.2.streams='nope'] {cfg}:9: sensors.2.streams: expected 'independent' "
                            f"or 'shared' (found 'nope')"]
    cfg = write(tmp_path, SENSORS + "sweep:\n  zip:\n    sensors.5.enabled: [true, false]\n    seed: [1, 2]\n")
    assert refused(cfg) == [f"{cfg}:10: sweep.zip.sensors.5.enabled: sensors is a list of 3 entries; index 5 is out "
                            f"of range (expected 0..2)"]
    cfg = write(tmp_path, SENSORS + "perturb:\n  samples: 2\n  params:\n    sensors.3.force_power: {dist: normal, "
                                    "rel_std: 0.1}\n")
    assert refused(cfg) == [f"{cfg}:11: perturb.params.sensors.3.force_power: sensors is a list of 3 entries; index 3 "
                            f"is out of range (expected 0..2)"]


def test_set_of_a_list_element(tmp_path):
    cfg = write(tmp_path, SENSORS)
    study = load_study(cfg, ["sensors.2.streams=shared"])
    assert [s["type"] for s in study.runs[0]["params"]["sensors"]] == ["converter", "converter", "band_limited_noise"]
    assert study.runs[0]["params"]["sensors"][2]["streams"] == "shared"
    # a bad value is reported at the command line, once
    assert refused(cfg, "--set", "sensors.2.streams=share") == [
        f"{cfg} (--set): sensors.2.streams: expected 'independent' or 'shared' (found 'share')"]
    assert refused(cfg, "--set", "sensors.0.streams=shared") == [f"{cfg} (--set): sensors.0.streams: unknown key"]
    assert refused(cfg, "--set", "sensors.3.streams=shared") == [
        f"{cfg} (--set): sensors.3.streams: sensors is a list of 3 entries; index 3 is out of range (expected 0..2)"]
    assert refused(cfg, "--set", "sensors.first.enabled=false") == [
        f"{cfg} (--set): sensors.first.enabled: sensors is a list of 3 entries; expected an index (0..2) after "
        f"sensors, found 'first'"]
    # an element of a list of numbers, in a file with studies: too
    multi = write(tmp_path, """\
        studies:
          - study: a
            controllers: {none: {}}
            vrths: {records: {s: {type: synthetic, seed: 1, duration_s: 1.0}}, scaling: {pga_g: [0.2, 0.4]}}
        """, "m.yaml")
    study = load_studies(multi, ["a.vrths.scaling.pga_g.1=0.3"])[0]
    assert study.config.vrths.scaling.pga_g == [0.2, 0.3]
    assert refused(multi, "--set", "a.vrths.scaling.pga_g.2=0.3") == [
        f"{multi} (--set, study a): vrths.scaling.pga_g.2: vrths.scaling.pga_g is a list of 2 entries; index 2 is "
        f"out of range (expected 0..1)"]


# ----------------------------------------------------------------------------------------------
# messages in plain words: no pydantic internals, "did you mean" for unknown keys


def test_a_literal_field_says_what_it_expected(tmp_path):
    # before: "vrths.partition.literal['silva2020']: Input should be 'silva2020'" and a second error
    base = """\
        study: p
        plant: {model: silva2020}
        controllers: {none: {}}
        vrths:
          structure: {benchmark_case: 1}
          records: {el: {builtin: el_centro}}
        """
    for text, expected in [
        ("  partition: silva202", "vrths.partition: expected 'silva2020' (found 'silva202')"),
        ("  partition: 5", "vrths.partition: expected silva2020 or {type: silva2020, specimen, force_delay_ticks, "
                           "m_e, k_e, zeta_e} (found 5)"),
        ("  partition: {type: silva2020, specimen: drwn}", "vrths.partition.specimen: expected 'drawn' or 'nominal' "
                                                           "(found 'drwn')"),
        ("  partition: silva2020\n  protocol: publishd", "vrths.protocol: expected 'published' or 'rths' "
                                                         "(found 'publishd')"),
        ("  pad_s: 0", "vrths.structure.benchmark_case: expected 1, 2, 3 or 4 (found 5)"),
    ]:
        text = textwrap.dedent(base) + text + "\n"
        cfg = write(tmp_path, text.replace("benchmark_case: 1", "benchmark_case: 5") if "pad_s" in text else text)
        out = refused(cfg)
        assert len(out) == 1 and out[0].startswith(f"{cfg}:") and out[0].endswith(expected), (text, out)
        assert "literal[" not in out[0] and "Input should" not in out[0]


def test_unknown_keys_say_did_you_mean(tmp_path):
    cfg = write(tmp_path, """\
        study: unk
        sampel_rate_hz: 100
        signals: {sine: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_sec: 1}}
        plant: {actuator: {mm: 3}, dampr: {}}
        controllers: {proposed: {kpp: 1}, x: {type: im, spacng: 2}}
        vrths:
          records: {a: {type: synthetic, seed: 1, durtion_s: 3}, b: {builtin: kobe, nam: x}}
          partition: {type: silva2020, specimem: drawn}
        """)
    out = refused(cfg)
    for line in [f"{cfg}:2: sampel_rate_hz: unknown key; did you mean 'sample_rate_hz'?",
                 f"{cfg}:3: signals.sine.duration_sec: unknown key; did you mean 'duration_s'?",
                 f"{cfg}:4: plant.actuator.mm: unknown key; did you mean 'm'?",
                 f"{cfg}:4: plant.dampr: unknown key; did you mean 'damper'?",
                 f"{cfg}:5: controllers.proposed.kpp: unknown key; did you mean 'kp'?",
                 f"{cfg}:5: controllers.x.spacng: unknown key; did you mean 'spacing'?",
                 f"{cfg}:7: vrths.records.a.durtion_s: unknown key; did you mean 'duration_s'?",
                 f"{cfg}:7: vrths.records.b.nam: unknown key; did you mean 'name'?",
                 f"{cfg}:8: vrths.partition.specimem: unknown key; did you mean 'specimen'?"]:
        assert line in out, (line, out)
    # and with no close key, no guess
    assert f"{cfg} (--set): colour: unknown key" in refused(cfg, "--set", "colour=red")
    # a --set key, a multi-study file's top level, a reference's keys
    assert f"{cfg} (--set): seeed: unknown key; did you mean 'seed'?" in refused(cfg, "--set", "seeed=1")
    multi = write(tmp_path, "studis: []\n", "m.yaml")
    assert f"{multi}:1: studis: unknown key; did you mean 'studies'?" in refused(multi)  # a one-study file, then
    multi = write(tmp_path, "studies: [{study: a}]\ndefault: {}\n", "m2.yaml")
    assert refused(multi) == [f"{multi}:1: a multi-study file holds `studies:` (a list of studies) and an optional "
                              f"`defaults:` mapping; unknown key 'default'; did you mean 'defaults'?"]
    ref = write(tmp_path, f"study: r\nsignals: {{sine: {SINE}}}\n"
                          "controllers: {im: {nominal: {from: x, ordr: 2}}}\n", "r.yaml")
    assert refused(ref) == [f"{ref}:3: controllers.im.nominal: expected {{from, order}}, found keys ['from', 'ordr'] "
                            f"(unknown key 'ordr'; did you mean 'order'?)"]  # and not a second error for the field


def test_unknown_keys_of_a_user_block_say_did_you_mean(tmp_path):
    shutil.copy(DOC_EXAMPLES / "phase_lead_pi.py", tmp_path / "phase_lead_pi.py")
    cfg = write(tmp_path, f"""\
        study: b
        signals: {{sine: {SINE}}}
        controllers:
          lead: {{block: phase_lead_pi.py:PhaseLeadPI, lead_mss: 20}}
        """)
    assert refused(cfg) == [f"{cfg}:4: controllers.lead.lead_mss: unknown key; did you mean 'lead_ms'?"]


def test_unknown_keys_of_the_measured_data_settings_say_did_you_mean(tmp_path):
    from rths.commands.measured_settings import load_settings
    from rths.measured.evaluate import EvaluateConfig

    cfg = write(tmp_path, "controler: lab\nindicators: {profile: [seed]}\n")
    with pytest.raises(ConfigError) as exc:
        load_settings(EvaluateConfig, cfg)
    assert sorted(exc.value.issues) == [(f"{cfg}:1: controler", "unknown key; did you mean 'controller'?"),
                                        (f"{cfg}:2: indicators.profile", "unknown key; did you mean 'profiles'?")]


# ----------------------------------------------------------------------------------------------
# the catch-all and its switch


def test_the_catch_all_names_the_file_and_the_site_and_its_switch_turns_it_off(tmp_path, monkeypatch):
    import rths.study.load as load_mod

    cfg = write(tmp_path, f"study: s\nsignals: {{sine: {SINE}}}\ncontrollers: {{none: {{}}}}\n")

    def boom(*args, **kwargs):
        raise RuntimeError("a bug")

    for module, name in ((load_mod, "_load_one"), (load_mod, "parse_items")):  # in a study, and before any
        with monkeypatch.context() as m:
            m.setattr(module, name, boom)
            m.setenv(CATCH_ALL_SWITCH, "0")
            with pytest.raises(ConfigError) as exc:
                load_studies(cfg)
            (loc, msg), = exc.value.issues
            assert loc == str(cfg) and re.fullmatch(rf"{INTERNAL_ERROR} \(RuntimeError at load\.py:\d+: a bug\); "
                                                    rf"please report it", msg), msg
            res = invoke("validate", cfg)
            assert res.exit_code == 2 and INTERNAL_ERROR in res.output
            m.setenv(CATCH_ALL_SWITCH, "1")
            with pytest.raises(RuntimeError, match="a bug"):
                load_studies(cfg)
