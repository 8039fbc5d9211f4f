"""Paired comparisons of a perturbed study: the statistics against hand-computed cases, the
pairing itself (every controller sees the same plants, records and noise), paired.parquet,
its printing and its figure."""


import numpy as np
import pandas as pd
import pytest
from helpers import invoke

from rths.results.paired import (
    bootstrap_ci,
    bootstrap_rng,
    paired_table,
    percentile_interval,
    quantile_inf,
    resample_indices,
    sample_columns,
)
from rths.study import load_study

INF = np.inf


# ----------------------------------------------------------------------------------------------
# statistics


def test_quantile_inf_is_numpys_on_finite_data_and_handles_failures(rng):
    x = rng.normal(size=37)
    for q in (0.0, 0.1, 0.5, 0.9, 0.95, 1.0):
        assert quantile_inf(x, q) == pytest.approx(np.quantile(x, q), abs=1e-15)
    # sorted [1, 2, 3, inf, inf]: h = 4 q
    v = [3.0, INF, 1.0, INF, 2.0]
    assert quantile_inf(v, 0.5) == 3.0  # h = 2: exactly the third value
    assert quantile_inf(v, 0.25) == 2.0
    assert quantile_inf(v, 0.4) == pytest.approx(2.6)  # between 2 and 3
    assert quantile_inf(v, 0.6) == INF  # h = 2.4: between 3 and inf
    assert quantile_inf(v, 0.9) == INF  # between inf and inf (numpy gives NaN there)
    with np.errstate(invalid="ignore"):
        assert np.isnan(np.quantile(v, 0.9))
    assert quantile_inf([[1.0, 2.0], [5.0, INF]], 0.5, axis=1).tolist() == [1.5, INF]


def test_bootstrap_ci_by_hand():
    values = np.array([1.0, 2.0, 3.0, 4.0])
    idx = np.array([[0, 0, 0, 0], [0, 1, 2, 3], [3, 3, 3, 3], [1, 1, 2, 2], [0, 3, 0, 3]])
    # resampled means: 1, 2.5, 4, 2.5, 2.5; percentile interval at level 0.5: the 25 % and 75 %
    # quantiles of [1, 2.5, 2.5, 2.5, 4] = 2.5 and 2.5; at 0.8: 10 % -> 1 + 0.4 * 1.5 = 1.6, 90 % -> 3.4
    est, lo, hi = bootstrap_ci(values, lambda x: x.mean(axis=-1), indices=idx, level=0.5)
    assert (est, lo, hi) == (2.5, 2.5, 2.5)
    est, lo, hi = bootstrap_ci(values, lambda x: x.mean(axis=-1), indices=idx, level=0.8)
    assert lo == pytest.approx(1.6) and hi == pytest.approx(3.4)
    # a unit of two cases is resampled whole: units (1, 2), (3, 4) -> resample [0, 0] has mean 1.5
    est, lo, hi = bootstrap_ci(np.array([[1.0, 2.0], [3.0, 4.0]]), lambda x: x.mean(axis=-1),
                               indices=np.array([[0, 0], [1, 1], [0, 1]]), level=0.5)
    assert est == 2.5 and lo == pytest.approx(2.0) and hi == pytest.approx(3.0)  # quantiles of [1.5, 2.5, 3.5]
    assert percentile_interval([1.0, np.nan, 3.0], 0.5) == (1.5, 2.5)


def test_bootstrap_ci_of_a_mean_has_the_textbook_width_and_is_seeded():
    x = np.random.default_rng(1).normal(10.0, 2.0, size=400)
    est, lo, hi = bootstrap_ci(x, lambda v: v.mean(axis=-1), n_boot=4000, seed=3)
    se = x.std(ddof=1) / np.sqrt(len(x))  # 0.1: the interval is about +-1.96 se
    assert est == pytest.approx(x.mean())
    assert (hi - lo) / (2 * 1.96 * se) == pytest.approx(1.0, abs=0.08)
    assert lo < est < hi
    assert bootstrap_ci(x, lambda v: v.mean(axis=-1), n_boot=500, seed=3) == \
        bootstrap_ci(x, lambda v: v.mean(axis=-1), n_boot=500, seed=3)
    assert bootstrap_ci(x, lambda v: v.mean(axis=-1), n_boot=500, seed=4) != \
        bootstrap_ci(x, lambda v: v.mean(axis=-1), n_boot=500, seed=3)


def _table(a, b, signal="s"):
    """An indicator table of two controllers on the same 5 samples; inf marks a diverged run."""
    rows = []
    for ctrl, vals in (("A", a), ("B", b)):
        for seed, v in zip((11, 12, 13, 14, 15), vals):
            rows.append({"signal": signal, "controller": ctrl, "seed": seed,
                         "status": "diverged" if v == INF else "ok", "j2_nrms_pct": np.nan if v == INF else v})
    return pd.DataFrame(rows)


def test_win_rates_failure_rate_mean_and_quantiles_by_hand():
    df = _table([1.0, 2.0, INF, 3.0, INF], [2.0, 2.0, 1.0, INF, INF])
    t = paired_table(df, ["seed"], indicators=["j2_nrms_pct"], n_boot=200, seed=1).set_index("controller")
    # A < B on sample 11 and 14 (3 < a failure), ties on 12 and 15 (two failures), loses on 13
    assert t.loc["A", "win_vs_B"] == pytest.approx((2 + 0.5 * 2) / 5)
    assert t.loc["B", "win_vs_A"] == pytest.approx((1 + 0.5 * 2) / 5)
    assert t.loc["A", "n_runs"] == 5 and t.loc["A", "n_failed"] == 2 and t.loc["B", "n_failed"] == 2
    assert t.loc["A", "failure_rate"] == pytest.approx(0.4)
    assert t.loc["A", "mean"] == pytest.approx(2.0)  # the ok runs: 1, 2, 3
    assert t.loc["B", "mean"] == pytest.approx(5.0 / 3)
    assert t.loc["A", "q50"] == 3.0 and t.loc["A", "q90"] == INF
    assert t.loc["B", "q50"] == 2.0
    for col in ("mean", "failure_rate", "win_vs_B"):
        assert t.loc["A", f"{col}_lo"] <= t.loc["A", col] <= t.loc["A", f"{col}_hi"]
    # the same resamples for both controllers: the two win rates add up to 1 in every resample,
    # so their intervals mirror each other
    assert t.loc["A", "win_vs_B_lo"] == pytest.approx(1 - t.loc["B", "win_vs_A_hi"])
    assert t.loc["A", "win_vs_B_hi"] == pytest.approx(1 - t.loc["B", "win_vs_A_lo"])


def test_resamples_are_shared_between_controllers():
    # B is A shifted by 1 on every sample: the paired resamples keep q50(B) - q50(A) = 1 exactly
    a = [0.5, 3.0, 1.0, 7.0, 2.0]
    df = _table(a, [v + 1 for v in a])
    t = paired_table(df, ["seed"], indicators=["j2_nrms_pct"], n_boot=300, seed=2).set_index("controller")
    for col in ("mean", "mean_lo", "mean_hi", "q50", "q50_lo", "q50_hi", "q90_lo", "q90_hi"):
        assert t.loc["B", col] - t.loc["A", col] == pytest.approx(1.0), col
    assert t.loc["A", "win_vs_B"] == 1.0 and t.loc["A", "win_vs_B_lo"] == 1.0


def test_resample_indices_are_seeded():
    a = resample_indices(7, 20, bootstrap_rng(5))
    assert a.shape == (20, 7) and a.min() >= 0 and a.max() <= 6
    assert (a == resample_indices(7, 20, bootstrap_rng(5))).all()
    assert not (a == resample_indices(7, 20, bootstrap_rng(6))).all()


# ----------------------------------------------------------------------------------------------
# the nominal trial: paired like any sample, reported apart from the draws

# 5 plant samples (seeds 101..105, perturbed plant.x) x 2 records; B diverges once (u2, r2).
# A's wins per sample: u0 1 (1 < 2, 4 > 3), u1 2, u2 2 (2 < a failure), u3 1, u4 1: 7 of 10.
HAND_A = [(1.0, 4.0), (1.0, 1.0), (2.0, 2.0), (3.0, 1.0), (5.0, 1.0)]
HAND_B = [(2.0, 3.0), (2.0, 2.0), (3.0, INF), (2.0, 2.0), (4.0, 3.0)]
HAND_AXES = ["plant.x", "seed", "trial"]  # the perturbation group's columns, as config.axes lists them


def _hand(trials=None, controllers=(("A", HAND_A), ("B", HAND_B))):
    """The hand table; ``trials`` numbers the 5 samples (None: no trial column)."""
    rows = []
    for ctrl, vals in controllers:
        for u, pair in enumerate(vals):
            for rec, v in zip(("r1", "r2"), pair):
                rows.append({"signal": rec, "controller": ctrl, "plant.x": 1.0 + 0.1 * u, "seed": 101 + u,
                             **({} if trials is None else {"trial": trials[u]}),
                             "status": "diverged" if v == INF else "ok", "j2_nrms_pct": np.nan if v == INF else v})
    return pd.DataFrame(rows)


def _hand_paired(df, n_boot=2000):
    axes = [a for a in HAND_AXES if a in df.columns]
    return paired_table(df, axes, ["plant.x"], indicators=["j2_nrms_pct"], n_boot=n_boot, seed=4)


def _interval_holds(r, col):
    return r[f"{col}_lo"] < r[f"{col}_hi"] and r[f"{col}_lo"] <= r[col] <= r[f"{col}_hi"]


@pytest.mark.parametrize("trials", [None, [1, 2, 3, 4, 5], [5, 3, 1, 2, 4]], ids=["no-trial", "trials", "reordered"])
def test_hand_case_without_the_nominal_pairs_every_sample(trials):
    t = _hand_paired(_hand(trials)).set_index("controller")
    assert list(t["trials"]) == ["draws", "draws"]  # one comparison group: trial is no sweep axis
    a, b = t.loc["A"], t.loc["B"]
    assert a["n_samples"] == b["n_samples"] == 5 and a["n_runs"] == b["n_runs"] == 10
    assert a["win_vs_B"] == pytest.approx(7 / 10) and b["win_vs_A"] == pytest.approx(3 / 10)
    assert a["mean"] == pytest.approx(21 / 10) and b["mean"] == pytest.approx(23 / 9)  # B: its 9 ok runs
    assert b["n_failed"] == 1 and b["failure_rate"] == pytest.approx(1 / 10) and a["failure_rate"] == 0.0
    assert a["q50"] == 1.5 and b["q50"] == 2.5 and b["q90"] == INF  # B's failure is above its 9th value
    for r, cols in ((a, ("win_vs_B", "mean")), (b, ("win_vs_A", "mean", "failure_rate"))):
        for col in cols:
            assert _interval_holds(r, col), col
    assert a["win_vs_B_lo"] == pytest.approx(1 - b["win_vs_A_hi"])  # the same resamples for both


@pytest.mark.parametrize("trials", [[0, 1, 2, 3, 4], [0, 4, 2, 3, 1]], ids=["nominal", "reordered"])
def test_hand_case_with_the_nominal_reports_it_apart_from_the_draws(trials):
    t = _hand_paired(_hand(trials))
    assert list(t["trials"]) == ["draws", "draws", "nominal", "nominal"]
    d, n = (t[t.trials == k].set_index("controller") for k in ("draws", "nominal"))
    # the 4 draws: 8 paired runs, A wins 6 (u1 2, u2 2, u3 1, u4 1)
    assert (d["n_samples"] == 4).all() and (d["n_runs"] == 8).all()
    assert d.loc["A", "win_vs_B"] == pytest.approx(6 / 8) and d.loc["B", "win_vs_A"] == pytest.approx(2 / 8)
    assert d.loc["A", "mean"] == pytest.approx(16 / 8) and d.loc["B", "mean"] == pytest.approx(18 / 7)
    assert d.loc["B", "failure_rate"] == pytest.approx(1 / 8)
    for arm, col in (("A", "win_vs_B"), ("B", "win_vs_A"), ("A", "mean"), ("B", "mean"), ("B", "failure_rate")):
        assert _interval_holds(d.loc[arm], col), (arm, col)
    # the nominal: its 2 cases, paired; one plant, not a random draw: no bootstrap interval
    assert (n["n_samples"] == 1).all() and (n["n_runs"] == 2).all()
    assert n.loc["A", "win_vs_B"] == 0.5 and n.loc["A", "mean"] == 2.5 and n.loc["B", "mean"] == 2.5
    assert n[[c for c in n.columns if c.endswith(("_lo", "_hi"))]].isna().all().all()
    # the draws' rows are those of the draws alone: the nominal does not enter their bootstrap
    if trials == [0, 1, 2, 3, 4]:
        alone = _hand_paired(_hand(trials).query("trial != 0"))
        pd.testing.assert_frame_equal(t[t.trials == "draws"].reset_index(drop=True), alone)


def test_rows_in_any_order_and_more_controllers_keep_the_pairs():
    base = _hand_paired(_hand([0, 1, 2, 3, 4]), n_boot=200).set_index(["trials", "controller"])
    c = [(v[0] + 0.5, v[1]) for v in HAND_A]
    more = _hand([0, 1, 2, 3, 4], controllers=(("C", c), ("B", HAND_B), ("A", HAND_A)))
    shuffled = more.sample(frac=1.0, random_state=3)
    t = _hand_paired(shuffled, n_boot=200).set_index(["trials", "controller"])
    for col in ("n_samples", "n_runs", "n_failed", "mean", "q50", "failure_rate", "win_vs_B"):
        assert t.loc[("draws", "A"), col] == pytest.approx(base.loc[("draws", "A"), col]), col
        assert t.loc[("nominal", "A"), col] == pytest.approx(base.loc[("nominal", "A"), col]), col


def test_runs_that_do_not_pair_are_refused():
    df = _hand([0, 1, 2, 3, 4])
    twice = pd.concat([df.assign(**{"indicators.profile": "seed"}), df.assign(**{"indicators.profile": "silva2020"})])
    with pytest.raises(ValueError, match="differ in indicators.profile"):
        _hand_paired(twice)  # a column the axes do not name would mix two runs in one cell
    assert len(paired_table(twice, [*HAND_AXES, "indicators.profile"], ["plant.x"], indicators=["j2_nrms_pct"],
                            n_boot=20)) == 8  # named: two comparison groups
    with pytest.raises(ValueError, match="without a sample 'seed'"):
        _hand_paired(df.assign(seed=df["seed"].where(df["trial"] != 0)))


# ----------------------------------------------------------------------------------------------
# pairing in a perturbed study

PERTURBED = """
study: mc
seed: 9
plant:
  sensor_noise: {displacement_rms_m: 1.0e-5, force_rms_n: 5.0}
signals:
  sine: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1.0, ramp_s: 0.25}
  chirp: {type: chirp, f0_hz: 0.5, f1_hz: 4, amplitude_m: 0.005, duration_s: 1.0}
controllers:
CONTROLLERS
perturb:
  samples: 6
  params:
    plant.actuator.m: {dist: normal, rel_std: 0.1}
    plant.damper.i: {dist: uniform, low: 0.0, high: 1.0}
comparison: {bootstrap: 200}
"""


def _write(tmp_path, controllers, name="c.yaml"):
    p = tmp_path / name
    p.write_text(PERTURBED.replace("CONTROLLERS", controllers))
    return p


def _draws(study):
    """{(sample seed, case, controller): (plant, noise seed)} of a study's runs."""
    return {(r["params"]["seed"], r["signal"], r["controller"]): r["params"]["plant"] for r in study.runs}


def test_every_controller_sees_the_same_plants_records_and_noise(tmp_path):
    two = load_study(_write(tmp_path, "  aem_ac: {}\n  proposed: {kp: 2.0}\n"))
    draws = _draws(two)
    seeds = sorted({k[0] for k in draws})
    assert len(seeds) == 6
    for s in seeds:
        for case in ("sine", "chirp"):
            a, b = draws[(s, case, "aem_ac")], draws[(s, case, "proposed")]
            assert a == b  # the perturbed plant and the noise seed
        assert draws[(s, "sine", "proposed")] == draws[(s, "chirp", "proposed")]  # one plant per sample
    noise = [draws[(s, "sine", "aem_ac")]["sensor_noise"]["seed"] for s in seeds]
    assert len(set(noise)) == 6  # every sample its own noise
    masses = [draws[(s, "sine", "aem_ac")]["actuator"]["m"] for s in seeds]
    assert len(set(masses)) == 6
    # the draws do not depend on the controllers: removing one, adding one, reordering
    for ctrls in ("  proposed: {kp: 2.0}\n", "  proposed: {kp: 2.0}\n  im: {}\n  aem_ac: {}\n"):
        other = _draws(load_study(_write(tmp_path, ctrls, "d.yaml")))
        for (s, case, _ctrl), plant in other.items():
            assert plant == draws[(s, case, "proposed")]


def test_perturbed_run_writes_prints_and_plots_the_paired_summary(tmp_path):
    cfg = _write(tmp_path, "  aem_ac: {}\n  proposed: {kp: 2.0}\n")
    res = invoke("run", cfg, "--out", tmp_path / "out")
    assert res.exit_code == 0, res.output
    assert "paired comparison" in res.output and "wins vs aem_ac" in res.output
    folder = tmp_path / "out" / "mc"
    paired = pd.read_parquet(folder / "paired.parquet")
    assert set(paired["controller"]) == {"aem_ac", "proposed"}
    assert set(paired["indicator"]) == {"j2_nrms_pct", "j3_peak_pct"}
    assert (paired["n_runs"] == 12).all()  # 6 samples x 2 signals
    # recomputed from the indicator table, by hand: the win rate of proposed over aem_ac on J2
    df = pd.read_parquet(folder / "indicators.parquet")
    a = df[df.controller == "proposed"].set_index(["seed", "signal"])["j2_nrms_pct"]
    b = df[df.controller == "aem_ac"].set_index(["seed", "signal"])["j2_nrms_pct"].reindex(a.index)
    row = paired[(paired.controller == "proposed") & (paired.indicator == "j2_nrms_pct")].iloc[0]
    assert row["win_vs_aem_ac"] == pytest.approx(((a < b).sum() + 0.5 * (a == b).sum()) / len(a))
    assert row["mean"] == pytest.approx(a.mean())
    assert row["q90"] == pytest.approx(np.quantile(a, 0.9))
    # bit for bit again
    before = (folder / "paired.parquet").read_bytes()
    assert invoke("run", cfg, "--out", tmp_path / "out", "-q").exit_code == 0
    assert (folder / "paired.parquet").read_bytes() == before
    res = invoke("plot", folder)
    assert res.exit_code == 0, res.output
    assert (folder / "figures" / "j_distribution_mc.png").is_file()
    bars = folder / "figures" / "j_bars_mc.png"
    assert bars.is_file()  # one bar per controller over the samples, not one per sample
    res = invoke("report", folder)
    assert res.exit_code == 0 and "Paired comparison" in (folder / "report.html").read_text()


def test_an_unperturbed_study_writes_no_paired_table(tmp_path):
    cfg = tmp_path / "p.yaml"
    cfg.write_text(PERTURBED.replace("CONTROLLERS", "  im: {}\n").split("perturb:")[0])
    assert invoke("run", cfg, "--out", tmp_path / "o", "-q").exit_code == 0
    assert not (tmp_path / "o" / "mc" / "paired.parquet").exists()


def test_comparison_settings_are_checked(tmp_path):
    cfg = _write(tmp_path, "  im: {}\n")
    cfg.write_text(cfg.read_text().replace("comparison: {bootstrap: 200}",
                                           "comparison: {quantiles: [0.5, 1.5], indicators: [J2]}"))
    res = invoke("validate", cfg)
    assert res.exit_code == 2
    assert f"{cfg}:" in res.output and "comparison.quantiles" in res.output and "comparison.indicators" in res.output


def test_the_bundled_monte_carlo_example_on_a_few_plants(tmp_path):
    res = invoke("run", "example:robust/monte_carlo", "--out", tmp_path, "--set", "perturb.samples=3",
                 "--set", "vrths.duration_s=1", "--set", "comparison.bootstrap=50")
    assert res.exit_code == 0, res.output
    paired = pd.read_parquet(tmp_path / "monte_carlo" / "paired.parquet")
    assert list(dict.fromkeys(paired["controller"])) == ["paper", "tuned"]
    assert (paired["n_runs"] == 3).all() and "win_vs_tuned" in paired.columns


def _with_nominal(path):
    path.write_text(path.read_text().replace("samples: 6\n", "samples: 6\n  include_nominal: true\n"))
    return path


def _synthetic_indicators(study):
    """An indicator table of a study's runs (no simulation): a value that depends on the sample,
    the case and the controller only, so that equal pairs give equal numbers."""
    cases, ctrls = {"sine": 0, "chirp": 1}, {"aem_ac": 0, "proposed": 1}
    rows = []
    for r in study.runs:
        v = np.random.default_rng([r["params"]["seed"], cases[r["signal"]], ctrls[r["controller"]]]).gamma(4.0)
        rows.append({"signal": r["signal"], "controller": r["controller"], "status": "ok", "j2_nrms_pct": v,
                     **r["axes"]})
    return pd.DataFrame(rows)


def test_include_nominal_keeps_the_draws_pairing_and_pairs_the_nominal_among_itself(tmp_path):
    ctrls = "  aem_ac: {}\n  proposed: {kp: 2.0}\n"
    plain = load_study(_write(tmp_path, ctrls))
    nominal = load_study(_with_nominal(_write(tmp_path, ctrls, "n.yaml")))
    a, b = _draws(plain), _draws(nominal)
    assert set(a) < set(b) and all(b[k] == a[k] for k in a)  # the draws keep their seeds, plants and noise
    extra = {k[0] for k in b} - {k[0] for k in a}
    assert len(extra) == 1  # the nominal: one sample of its own
    (s0,) = extra
    nom = [b[(s0, case, ctrl)] for case in ("sine", "chirp") for ctrl in ("aem_ac", "proposed")]
    assert all(p == nom[0] for p in nom)  # every controller and case: the same plant and noise
    assert nom[0]["actuator"]["m"] == plain.config.plant.actuator.m  # the configured plant
    assert nom[0]["sensor_noise"]["seed"] not in {p["sensor_noise"]["seed"] for p in a.values()}
    # the paired tables: the draws' rows bit for bit those of the study without the nominal
    tp = paired_table(_synthetic_indicators(plain), plain.config.axes, sample_columns(plain.config),
                      indicators=["j2_nrms_pct"], n_boot=200, seed=plain.config.seed)
    tn = paired_table(_synthetic_indicators(nominal), nominal.config.axes, sample_columns(nominal.config),
                      indicators=["j2_nrms_pct"], n_boot=200, seed=nominal.config.seed)
    assert "trial" in nominal.config.axes and "trial" not in tn.columns
    pd.testing.assert_frame_equal(tn[tn.trials == "draws"].reset_index(drop=True), tp)
    assert (tp["n_runs"] == 12).all() and (tp["n_samples"] == 6).all()
    nom_rows = tn[tn.trials == "nominal"]
    assert len(nom_rows) == 2 and (nom_rows["n_runs"] == 2).all() and (nom_rows["n_samples"] == 1).all()


def test_a_perturbed_run_with_the_nominal_writes_honest_paired_numbers(tmp_path):
    # two controllers whose ranking depends on the plant (J3), 6 draws + the nominal, 1 s runs
    cfg = _with_nominal(_write(tmp_path, "  im: {}\n  aem_ac: {}\n"))
    cfg.write_text(cfg.read_text().replace("comparison: {bootstrap: 200}",
                                           "comparison: {bootstrap: 400, indicators: [j2_nrms_pct, j3_peak_pct]}"))
    res = invoke("run", cfg, "--out", tmp_path / "out")
    assert res.exit_code == 0, res.output
    assert "nominal im" in res.output and "nominal aem_ac" in res.output
    folder = tmp_path / "out" / "mc"
    paired = pd.read_parquet(folder / "paired.parquet")
    draws, nominal = paired[paired.trials == "draws"], paired[paired.trials == "nominal"]
    assert len(draws) == 4 and len(nominal) == 4  # 2 controllers x 2 indicators each
    assert (draws["n_runs"] == 12).all() and (draws["n_samples"] == 6).all()
    assert (nominal["n_runs"] == 2).all()
    wins = pd.concat([draws["win_vs_aem_ac"].dropna(), draws["win_vs_im"].dropna()])
    assert ((wins > 0) & (wins < 1)).any()  # not all 0/1
    assert (draws["mean_lo"] < draws["mean_hi"]).all()
    assert (draws["win_vs_aem_ac_lo"] < draws["win_vs_aem_ac_hi"]).any()
    # by hand from the indicator table: the draws alone
    df = pd.read_parquet(folder / "indicators.parquet").query("trial != 0")
    a = df[df.controller == "im"].set_index(["seed", "signal"])["j3_peak_pct"]
    b = df[df.controller == "aem_ac"].set_index(["seed", "signal"])["j3_peak_pct"].reindex(a.index)
    row = draws[(draws.controller == "im") & (draws.indicator == "j3_peak_pct")].iloc[0]
    assert row["win_vs_aem_ac"] == pytest.approx(((a < b).sum() + 0.5 * (a == b).sum()) / len(a))
    assert row["mean"] == pytest.approx(a.mean())
