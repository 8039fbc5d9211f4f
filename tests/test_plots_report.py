"""``rths plot`` and ``rths report`` (rths.commands.plots / .report) on small real results.

One module-scoped fixture runs a tiny tracking + vRTHS study (1 s sine and a 2 s synthetic
record, controllers im and proposed, with histories) and a short identification through
``rths.cli.app``; the commands are exercised through a local typer app built with their
``register`` functions. The last test renders the report in headless Chromium (skipped where
Chromium is not installed).
"""

import re
import shutil
import subprocess
import textwrap
from pathlib import Path

import pytest
from helpers import group_app, invoke

from rths import figures as figures_mod
from rths.commands import plots, report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

APP = group_app(plots.register, report.register)  # plot and report, as the main CLI registers them

TINY = """\
study: tiny
description: "plots & report test <script>alert(1)</script>"
save_histories: true
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}
vrths:
  structure: {preset: paper_3story}
  records:
    synth: {type: synthetic, seed: 1, duration_s: 2.0}
  scaling: {pga_g: [0.4]}
controllers:
  im: {nominal: {paper_table4: 2}}
  proposed: {}
"""

IDENT = """\
study: ident
kind: identify
identification:
  signal: {type: chirp, f0_hz: 0.5, f1_hz: 10.0, amplitude_m: 0.005, duration_s: 4.0}
  orders: [1, 2]
  delay_test: {frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 2.0}
  nperseg: 1024
"""


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    base = tmp_path_factory.mktemp("plots_report")
    (base / "tiny.yaml").write_text(textwrap.dedent(TINY))
    (base / "ident.yaml").write_text(textwrap.dedent(IDENT))
    root = base / "results"
    res = invoke("run", base / "tiny.yaml", "--out", root, "--quiet")
    assert res.exit_code == 0, res.output
    res = invoke("identify", base / "ident.yaml", "--out", root, "--quiet")
    assert res.exit_code == 0, res.output
    return root


@pytest.fixture(scope="module")
def figures(results):
    """`rths plot ROOT` with the default --out: each study's figures/ folder."""
    res = invoke("plot", results, app=APP)
    assert res.exit_code == 0, res.output
    listed = [Path(line) for line in res.stdout.splitlines() if line.strip()]
    return listed


# the report of the results root with --max-runs 1: the figures it must embed
REPORT_FIGURES = {"j_bars_tiny.png", "ate_bars_tiny.png", "jglobal_bars_tiny.png", "j_signals_tiny.png",
                  "tracking_sine_im.png", "dm_sine_im.png", "hysteresis_sine_im.png", "ate_sine.png",
                  "bode_ident.png", "identification_ident.png"}


@pytest.fixture(scope="module")
def page(results):
    out = report.write_report(results, max_runs=1)
    return out, out.read_text(encoding="utf-8")


def assert_png(path: Path):
    import matplotlib.image as mpimg
    import numpy as np

    assert path.read_bytes()[:8] == PNG_SIGNATURE, path
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200, (path, img.shape)
    assert float(np.std(img[..., :3])) > 0.01, f"{path} looks blank"


def test_plot_writes_expected_figures(results, figures):
    tiny = results / "tiny" / "figures"
    ident = results / "ident" / "figures"
    expected = [tiny / n for n in (
        "j_bars_tiny.png", "ate_bars_tiny.png", "jglobal_bars_tiny.png", "j_signals_tiny.png",
        "tracking_sine_im.png", "tracking_sine_proposed.png", "dm_sine_im.png", "dm_sine_proposed.png",
        "xhat_sine_proposed.png", "hysteresis_sine_im.png", "ate_sine.png",
        "tracking_synth_0.4g_im.png", "floors_synth_0.4g_im.png", "floors_synth_0.4g_proposed.png",
        "hysteresis_synth_0.4g_proposed.png", "xhat_synth_0.4g_proposed.png", "ate_synth_0.4g.png",
    )] + [ident / "bode_ident.png", ident / "identification_ident.png"]
    for p in expected:
        assert p in figures, f"{p.name} not listed"
    assert not (tiny / "xhat_sine_im.png").exists()  # im estimates nothing
    assert len(set(figures)) == len(figures)
    for p in figures:
        assert p.is_file()
        assert_png(p)


def test_plot_out_and_max_runs(results, tmp_path):
    out = tmp_path / "figs"
    res = invoke("plot", results / "tiny", "--out", out, "--max-runs", "1", app=APP)
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(Path(line).name for line in res.stdout.splitlines())
    runs = {re.sub(r"^(tracking|dm|xhat|hysteresis|floors)_", "", n) for n in names
            if re.match(r"^(tracking|dm|xhat|hysteresis|floors)_", n)}
    assert runs == {"sine_im.png"}  # one run: the first signal's first controller


def test_plot_skips_what_is_missing(results, tmp_path):
    """No histories: only the bar charts; an identification folder without the FRF: still a Bode."""
    folder = tmp_path / "tiny"
    folder.mkdir()
    for name in ("indicators.parquet", "summary.parquet"):
        shutil.copy(results / "tiny" / name, folder / name)
    paths = figures_mod.make_figures(folder, tmp_path / "out")
    assert {p.name for p in paths} == {"j_bars_tiny.png", "ate_bars_tiny.png", "jglobal_bars_tiny.png",
                                       "j_signals_tiny.png"}
    ident = tmp_path / "ident"
    ident.mkdir()
    shutil.copy(results / "ident" / "nominal_models.parquet", ident / "nominal_models.parquet")
    assert [p.name for p in figures_mod.make_figures(ident, tmp_path / "out2")] == ["bode_ident.png"]


@pytest.mark.parametrize("command", ["plot", "report"])
def test_bad_input_exits_2_naming_the_path(tmp_path, command):
    missing = tmp_path / "nowhere"
    res = invoke(command, missing, app=APP)
    assert res.exit_code == 2
    assert str(missing) in res.output and "no such folder" in res.output
    assert "Traceback" not in res.output
    empty = tmp_path / "empty"
    empty.mkdir()
    res = invoke(command, empty, app=APP)
    assert res.exit_code == 2 and str(empty) in res.output and "no rths results" in res.output
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "indicators.parquet").write_bytes(b"not parquet")
    res = invoke(command, broken, app=APP)
    assert res.exit_code == 2 and str(broken / "indicators.parquet") in res.output
    assert "Traceback" not in res.output


def test_report_is_one_self_contained_page(results, page):
    out, text = page
    assert out == results / "report.html" and out.is_file()
    assert text.startswith("<!DOCTYPE html>")
    # tables: per tracking study summary + indicators (+ config/provenance key tables), models for ident
    assert text.count("<table>") >= 5
    for needle in ("J2 NRMS [%] mean", "J4 NRMS floor 1 [%]", "synth@0.4g", "Nominal models", "delay_2hz_ms"):
        assert needle in text, needle
    # the figures are embedded (one <img> per figure, named in its caption); nothing else is loaded
    imgs = re.findall(r'<img src="([^"]*)"', text)
    names = re.findall(r"<figcaption>[^<]*\(([^()<]+\.png)\)</figcaption>", text)
    assert set(names) == REPORT_FIGURES and len(imgs) == len(names) == len(REPORT_FIGURES)
    assert all(src.startswith("data:image/png;base64,") for src in imgs)
    assert sorted(p.name for p in results.iterdir()) == ["ident", "report.html", "tiny"]  # nothing else written
    assert "http://" not in text and "https://" not in text
    assert not re.search(r"<(script|link|iframe)\b", text, re.I)
    assert not re.search(r"url\(", text)
    # text is escaped: the description's markup shows as text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    # resolved config and provenance
    assert "&quot;study&quot;: &quot;tiny&quot;" in text
    assert "library: numpy" in text and "rths version (results)" in text
    # display rounding: J1 of im (1.953125 ms) shows as 1.953
    assert "1.953" in text and "1.953125" not in text.split("<h3>Configuration</h3>")[0]


def test_report_cli_out(results, tmp_path):
    out = tmp_path / "sub" / "r.html"
    res = invoke("report", results / "ident", "--out", out, app=APP)
    assert res.exit_code == 0, res.output
    assert res.stdout.strip() == str(out)
    text = out.read_text(encoding="utf-8")
    assert text.count('<img src="data:image/png;base64,') == 2 and "bode_ident.png" in text


def _chromium():
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return "/usr/bin/chromium" if Path("/usr/bin/chromium").is_file() else None


CHECK_SCRIPT = """
<script>
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 200 && i.naturalHeight > 200; });
  var p = document.createElement("p");
  p.id = "rths-check";
  p.textContent = "images " + imgs.length + " decoded " + ok.length + " tables " +
                  document.getElementsByTagName("table").length;
  document.body.appendChild(p);
});
</script>
"""


def test_report_renders_in_headless_chromium(page, tmp_path):
    """Chromium loads the page from file:// with networking off; its DOM holds the tables and the
    images, every image decodes (a check script on a copy of the page counts them), and a
    screenshot is not blank."""
    exe = _chromium()
    if exe is None:
        pytest.skip("chromium not installed (apt-get install -y chromium)")
    out, text = page
    probe = tmp_path / "probe.html"
    probe.write_text(text.replace("</body>", CHECK_SCRIPT + "</body>"), encoding="utf-8")
    flags = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             "--disable-extensions", f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run(flags + ["--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert dom.returncode == 0, dom.stderr[-2000:]
    n_img = text.count("<img ")
    n_table = text.count("<table>")
    assert dom.stdout.count("<table>") == n_table
    assert dom.stdout.count("<img ") == n_img and n_img > 0
    m = re.search(r'id="rths-check">images (\d+) decoded (\d+) tables (\d+)<', dom.stdout)
    assert m, "the check script did not run"
    assert (int(m.group(1)), int(m.group(2)), int(m.group(3))) == (n_img, n_img, n_table)

    shot = tmp_path / "shot.png"
    res = subprocess.run(flags + ["--window-size=1280,2400", f"--screenshot={shot}", out.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(shot)[..., :3]
    assert img.shape[:2] == (2400, 1280)
    not_white = np.mean(np.any(img < 0.9, axis=-1))
    assert not_white > 0.02, f"screenshot nearly blank ({100 * not_white:.2f} % ink)"


def test_the_plot_command_default_is_the_figures_default():
    from rths.commands.plots import DEFAULT_MAX_RUNS

    assert DEFAULT_MAX_RUNS == figures_mod.DEFAULT_MAX_RUNS


# ----------------------------------------------------------------------------------------------
# the J bar charts: one bar per controller at the mean, the std as error bars, a log axis where
# one controller dwarfs the rest


class _Keep(figures_mod.common._Writer):
    """A writer that keeps each figure (the real one renders and clears it)."""

    def save(self, fig, stem, caption):
        self.items.append((fig, caption))


def _summary():
    import pandas as pd

    # J2: none 96 % against 1-4 % (96 / median(1.2, 2.5, 4.0) = 38 > 20: log); J3: 30 against 6-12 (linear);
    # J1: none 21 ms, proposed 0 ms (a zero: symlog); aem_ac's std NaN (one run: no error bar)
    return pd.DataFrame({
        "controller": ["none", "im", "aem_ac", "proposed"], "n_runs": [3, 3, 1, 3], "n_ok": [3, 3, 1, 3],
        "j1_delay_ms_mean": [21.0, 2.0, 1.0, 0.0], "j1_delay_ms_std": [1.0, 0.5, float("nan"), 0.0],
        "j2_nrms_pct_mean": [96.0, 4.0, 2.5, 1.2], "j2_nrms_pct_std": [3.0, 0.8, float("nan"), 0.3],
        "j3_peak_pct_mean": [30.0, 12.0, 8.0, 6.0], "j3_peak_pct_std": [5.0, 2.0, float("nan"), 1.0],
    })


def test_j_bars_have_std_error_bars_and_a_log_axis_where_one_controller_dwarfs_the_rest(tmp_path):
    from matplotlib.container import BarContainer, ErrorbarContainer

    from rths.figures.common import _bars_mean_std, dwarfs

    summary = _summary()
    w = _Keep(tmp_path)
    _bars_mean_std(w, summary, [], ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct"], "s", "j_bars_s", "J1-J3")
    (fig, caption), = w.items
    assert "error bars" in caption
    j1, j2, j3 = fig.axes
    assert (j1.get_yscale(), j2.get_yscale(), j3.get_yscale()) == ("symlog", "log", "linear")
    assert "(log scale)" in j2.get_title() and "scale" not in j3.get_title()
    for ax, c in zip(fig.axes, ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct"]):
        bars = [k for k in ax.containers if isinstance(k, BarContainer)]
        errs = [k for k in ax.containers if isinstance(k, ErrorbarContainer)]
        assert len(bars) == 1 and len(errs) == 1  # the spread is not a second bar
        assert [p.get_height() for p in bars[0]] == list(summary[f"{c}_mean"])
        segments = errs[0].lines[2][0].get_segments()  # one vertical segment per bar with a std
        mean, std = summary[f"{c}_mean"], summary[f"{c}_std"]
        with_std = [i for i in range(4) if std[i] == std[i]]
        assert len(segments) == len(with_std) == 3
        for seg, i in zip(segments, with_std):
            (x0, lo), (x1, hi) = seg
            assert x0 == x1 == i and lo == mean[i] - std[i] and hi == mean[i] + std[i]
    assert dwarfs([96, 4, 2.5, 1.2]) and not dwarfs([30, 12, 8, 6]) and dwarfs([20.1, 1]) and not dwarfs([19.9, 1])
    assert not dwarfs([5.0]) and not dwarfs([float("nan"), 3.0])
