"""The benchmark as a study: identification of the benchmark plant feeding every controller, the
seeded Monte Carlo with its nominal trial, config errors, and the shipped configs (a subset run)."""


import numpy as np
import pandas as pd
import pytest
from helpers import invoke, write

from rths.blocks.builtin.silva2020 import Silva2020Block
from rths.blocks.protocol import Context
from rths.plant import PlantParams
from rths.study.load import load_studies, load_study

STUDY = """\
study: trials
sample_rate_hz: 4096
plant: {model: silva2020}
seed: SEED
sensors:
  - {type: band_limited_noise}
  - {type: converter}
vrths:
  structure: {benchmark_case: 1}
  partition: silva2020
  integrator: zoh
  records: {el_centro: {builtin: el_centro}}
  scaling: {factor: [0.4]}
  duration_s: 2
perturb:
  samples: 4
  include_nominal: true
  params:
    plant.silva2020.b1: {dist: normal, mean: 425, std: 3.3}
    plant.silva2020.b2: {dist: normal, mean: 9.9976e4, std: 3.3e3}
    plant.silva2020.a3: {dist: normal, mean: 3.3, std: 1.3}
    plant.silva2020.k_e: {dist: normal, mean: 1.19e6, std: 5.0e4}
controllers: {none: {}, ats: {}}
"""


def trials(study):
    return [(r["axes"], r["params"]) for r in study.runs]


def test_seeded_trials_with_the_nominal_first(tmp_path):
    cfg = write(tmp_path, STUDY.replace("SEED", "11"), "t.yaml")
    a, b = load_study(cfg), load_study(cfg)
    assert len(a.runs) == 5 * 2  # the nominal trial + 4 draws, two controllers
    assert trials(a) == trials(b)  # the same seed: the same draws, seeds and noise seeds
    keys = ["plant.silva2020.b1", "plant.silva2020.b2", "plant.silva2020.a3", "plant.silva2020.k_e"]
    assert a.config.axes == [*keys, "seed", "trial"]
    rows = [r["axes"] for r in a.runs if r["controller"] == "none"]
    assert [r["trial"] for r in rows] == [0, 1, 2, 3, 4]
    assert [rows[0][k] for k in keys] == [425.0, 9.9976e4, 3.3, 1.19e6]  # trial 0: the configured values
    for r in rows[1:]:
        assert all(r[k] != rows[0][k] for k in keys)
    # every drawn value is in its run's parameters, and c_e follows the drawn k_e in the plant
    for run in a.runs:
        p = PlantParams.model_validate(run["params"]["plant"])
        assert p.silva2020.k_e == run["axes"]["plant.silva2020.k_e"]
        P = Silva2020Block.setup(p, Context(4096.0, 10)).P
        assert P.c_e == pytest.approx(2 * 0.0097 * np.sqrt(p.silva2020.k_e * 29.13), rel=1e-15)
        assert P.k_e == p.silva2020.k_e and P.b1 == run["axes"]["plant.silva2020.b1"]
    # noise: one seed per trial, shared by the controllers of a trial
    noise = {}
    for run in a.runs:
        seed = run["params"]["sensors"][0]["seed"]
        noise.setdefault(run["axes"]["trial"], set()).add(seed)
    assert all(len(s) == 1 for s in noise.values()) and len({s.pop() for s in noise.values()}) == 5
    # another study seed: other draws (the nominal trial stays nominal)
    c = load_study(write(tmp_path, STUDY.replace("SEED", "12"), "u.yaml"))
    other = [r["axes"] for r in c.runs if r["controller"] == "none"]
    assert [other[0][k] for k in keys] == [rows[0][k] for k in keys]
    assert all(other[i][k] != rows[i][k] for i in range(1, 5) for k in keys)
    # the draws do not depend on include_nominal (the same seeds, the same values)
    without_nominal = STUDY.replace("SEED", "11").replace("include_nominal: true", "include_nominal: false")
    d = load_study(write(tmp_path, without_nominal, "v.yaml"))
    assert [r["axes"] for r in d.runs if r["controller"] == "none"] == \
        [{k: v for k, v in r.items() if k != "trial"} for r in rows[1:]]


@pytest.mark.parametrize("edit, where, message", [
    (("benchmark_case: 1", "benchmark_case: 5"), ":9: vrths.structure.benchmark_case", "1, 2, 3 or 4"),
    (("benchmark_case: 1", "benchmark_case: true"), ":9: vrths.structure.benchmark_case", "1, 2, 3 or 4"),
    (("factor: [0.4]", "factor: [-0.4]"), ":13: vrths.scaling", "positive"),
    (("factor: [0.4]", "factor: [0]"), ":13: vrths.scaling", "positive"),
    (("partition: silva2020", "partition: nope"), ":10: vrths.partition", "silva2020"),
    (("plant: {model: silva2020}", "plant: {model: silva2020, silva2020: {k_e: -1}}"), ":3: plant.silva2020.k_e",
     "greater than 0"),
    (("plant: {model: silva2020}", "plant: {silva2020: {k_e: 1}}"), ":3: plant", "model silva2020"),
    (("{type: converter}", "{type: converter, quantum: 0}"), ":7: sensors.1.quantum", "greater than 0"),
    (("{type: band_limited_noise}", "{type: noise}"), ":6: sensors.0", "band_limited_noise"),
])
def test_bad_benchmark_settings_are_config_errors_with_file_and_line(tmp_path, edit, where, message):
    cfg = write(tmp_path, STUDY.replace("SEED", "1").replace(*edit), "bad.yaml")
    res = invoke("validate", cfg)
    assert res.exit_code == 2, res.output
    assert f"{cfg}{where}" in res.output and message in res.output, res.output


def test_a_partition_the_structure_cannot_hold_is_an_error(tmp_path):
    text = STUDY.replace("SEED", "1").replace("partition: silva2020", "partition: {type: silva2020, m_e: 5000}")
    res = invoke("validate", write(tmp_path, text, "p.yaml"))
    assert res.exit_code == 2 and "vrths" in res.output and "not positive definite" in res.output, res.output


@pytest.mark.slow
def test_identify_the_benchmark_plant_and_run_every_controller_from_it(tmp_path):
    """`rths identify` on the benchmark plant (held input, the composed loop), then every controller
    on a short benchmark case whose models come from it: the CI-sized subset of
    example:benchmark/silva2020 (the nominal trial and one draw, the first 9 s of El Centro)."""
    cfg = write(tmp_path, """\
        defaults: {sample_rate_hz: 4096, substeps: 2, plant: {model: silva2020}}
        studies:
          - study: ident
            kind: identify
            identification:
              signal: {type: chirp, f0_hz: 0.2, f1_hz: 20.0, amplitude_m: 0.005, duration_s: 12}
              input: held
              orders: [2, 3]
              nperseg: 4096
              delay_test: {frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 4}
              error_model: {nominal_order: 3}
              kfadc: {q: 4, spacing: 4}
          - study: bench
            seed: 5
            sensors: [{type: band_limited_noise}, {type: converter}]
            vrths:
              structure: {benchmark_case: 1}
              partition: silva2020
              integrator: zoh
              records: {el_centro: {builtin: el_centro}}
              scaling: {factor: [0.4]}
              duration_s: 9          # the record starts with 5 s of zeros
              pad_s: 1
            sweep: {indicators.profile: [silva2020, seed]}
            perturb:
              samples: 1
              include_nominal: true
              params:
                plant.silva2020.k_e: {dist: normal, mean: 1.19e6, std: 5.0e4}
            controllers:
              none: {}
              im: {nominal: {from: "study:ident", order: 3}, spacing: 4}
              pe: {delay_ms: {from: "study:ident"}}
              kf_adc: {spacing: 4, theta0: {from: "study:ident"}}
              aem_ac: {nominal: {from: "study:ident", order: 3}, spacing: 4}
              proposed: {nominal: {from: "study:ident", order: 3}, spacing: 4}
              ats: {}
              ats_openfresco: {type: ats, implementation: openfresco}
              lead_pi: {}
        """, "bench.yaml")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1, res.output  # runs at the actuator's capacity (below): not ok
    import json

    summary = json.loads((tmp_path / "out" / "ident" / "summary.json").read_text())
    assert summary["delay_2hz_ms"] == pytest.approx(101 / 4.096, abs=0.3)  # the plant's 24.63 ms at 2 Hz
    models = pd.read_parquet(tmp_path / "out" / "ident" / "nominal_models.parquet").set_index("order")
    assert models.loc[3, "fit_pct"] > 99.0 and models.loc[3, "status"] == "ok"
    df = pd.read_parquet(tmp_path / "out" / "bench" / "indicators.parquet")
    assert len(df) == 9 * 2 * 2
    assert set(df.controller) == {"none", "im", "pe", "kf_adc", "aem_ac", "proposed", "ats", "ats_openfresco",
                                  "lead_pi"}
    # under the published protocol the uncompensated loop (the plant's 25 ms and the unit delay against
    # the specimen's stiffness) is unstable: its actuator force reaches the 8900 N capacity, and the
    # run is a result with that status, not an error
    none = df[(df.controller == "none") & (df.trial == 0)]
    assert (none.status == "force_capacity").all() and none.capacity_limit.eq(8900.0).all()
    assert (none.capacity_value.abs() >= 8900.0).all() and none.fail_time_s.between(5.0, 10.0).all()
    assert df[df.controller == "none"].status.isin(["ok", "force_capacity"]).all()  # the draw: within 9 s or not
    # kf_adc's taps amplify the LVDT noise until the force saturates (README, "The RTHS benchmark"): the
    # benchmark refuses those runs too
    assert (df[df.controller == "kf_adc"].status == "force_capacity").all()
    others = df[~df.controller.isin(["none", "kf_adc"])]
    assert (others.status == "ok").all(), others[["controller", "status", "message"]]
    assert sorted(df.trial.unique()) == [0, 1] and set(df["indicators.profile"]) == {"silva2020", "seed"}
    assert df.loc[df.trial == 0, "plant.silva2020.k_e"].eq(1.19e6).all()
    nominal = df[(df.trial == 0) & (df["indicators.profile"] == "silva2020")].set_index("controller")
    # the compensators remove the 25 ms delay: J1 within 2 samples, J2 a few per cent
    for c in ("im", "aem_ac", "proposed", "ats", "ats_openfresco", "lead_pi"):
        assert nominal.loc[c, "j1_delay_ms"] <= 2e3 / 4096 or c == "lead_pi", c
        assert nominal.loc[c, "j2_nrms_pct"] < 15.0, c
    run = json.loads(next((tmp_path / "out" / "bench" / "runs").glob("*.json")).read_text())
    pe = [json.loads(p.read_text()) for p in (tmp_path / "out" / "bench" / "runs").glob("*.json")]
    pe = [r for r in pe if r["params"]["controller"]["type"] == "pe"]
    assert pe and all(r["params"]["controller"]["delay_ms"] == summary["pe_delay_ms"] for r in pe)
    assert run["params"]["vrths"]["partition"]["type"] == "silva2020"


def test_the_shipped_benchmark_configs_expand_to_the_issue_grid():
    from rths.bundled import example_path

    studies = load_studies(example_path("benchmark/silva2020"))
    ident, bench = studies
    assert ident.kind == "identify" and ident.config.sample_rate_hz == 4096
    assert ident.config.identification.input == "held"
    cfg = bench.config
    assert cfg.sample_rate_hz == 4096 and cfg.vrths.partition.type == "silva2020"
    assert cfg.vrths.scaling.factor == [0.4] and cfg.vrths.pad_s == 0 and cfg.vrths.protocol == "published"
    assert (cfg.vrths.partition.specimen, cfg.vrths.partition.force_delay_ticks) == ("drawn", 1)
    assert cfg.sensors[0].streams == "shared" and cfg.plant.capacity.force_n == 8900.0
    assert set(cfg.controllers) == {"none", "lead_pi", "im", "pe", "kf_adc", "aem_ac", "proposed", "ats",
                                    "ats_openfresco"}
    assert len(bench.runs) == 9 * 4 * 3 * 21 * 2  # x both criteria profiles
    sims = {str(sorted((k, str(v)) for k, v in r["params"].items() if k != "indicators")) for r in bench.runs}
    assert len(sims) == 9 * 4 * 3 * 21
    assert {r["axes"]["vrths.structure.benchmark_case"] for r in bench.runs} == {1, 2, 3, 4}
    assert {r["axes"]["trial"] for r in bench.runs} == set(range(21))
    [single] = load_studies(example_path("benchmark/identification"))
    assert single.config.identification == ident.config.identification
