"""Files rths writes have the user's umask, as any other file the user writes: 0644 under umask
022 (a colleague can read shared results), 0600 under 077. The atomic writers create a temporary
file with ``mkstemp`` (0600) and rename it; they set the mode first (rths.results.io)."""

import os
import stat
import subprocess
import sys
import textwrap

import pytest

from rths.results import io as rio

STUDY = """\
study: perms
save_histories: true
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
controllers:
  none: {}
  im: {nominal: {paper_table4: 2}}
sweep:
  controllers.im.spacing: [1, 2]
select: {minimize: j2_nrms_pct, controller: im}
"""


def _modes(root):
    return {p.relative_to(root).as_posix(): stat.S_IMODE(p.stat().st_mode) for p in root.rglob("*") if p.is_file()}


@pytest.mark.slow
@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_results_figures_and_report_have_the_umask(tmp_path, mask, mode):
    cfg = tmp_path / "perms.yaml"
    cfg.write_text(textwrap.dedent(STUDY))
    out = tmp_path / "out"
    # one process under that umask: rths run, rths plot, rths report
    script = textwrap.dedent(f"""\
        import os
        os.umask({mask:#o})
        from rths.cli import app
        for args in (["run", {str(cfg)!r}, "--out", {str(out)!r}, "-q"], ["plot", {str(out / "perms")!r}],
                     ["report", {str(out / "perms")!r}]):
            app(args, standalone_mode=False)
        """)
    env = dict(os.environ, RTHS_JIT="0")  # the kernels as written: no compile, the same files
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    modes = _modes(out / "perms")
    kinds = {"indicators.parquet", "summary.parquet", "selection.json", "report.html"}
    assert kinds <= set(modes), sorted(modes)
    assert any(k.startswith("runs/") for k in modes) and any(k.startswith("histories/") for k in modes)
    assert any(k.startswith("figures/") and k.endswith(".png") for k in modes)
    assert {k: m for k, m in modes.items() if m != mode} == {}, f"umask {mask:#o}: expected {mode:#o}"


def test_the_atomic_writers_and_generated_kernels_have_the_umask(tmp_path, monkeypatch):
    import pyarrow as pa

    from rths.blocks import kernels

    monkeypatch.setattr(kernels, "CACHE_DIR", str(tmp_path / "cache"))
    old = os.umask(0o077)
    try:
        monkeypatch.setattr(rio, "_UMASK", None)  # read once per process: read it again here
        assert rio.umask() == 0o077 and rio.file_mode() == 0o600
        rio.atomic_write_bytes(tmp_path / "a.json", b"{}")
        rio.atomic_write_parquet(tmp_path / "a.parquet", pa.table({"x": [1.0]}), durable=False)
        gen = kernels.write_generated("rths_perm_probe", "x = 1\n")
        assert {stat.S_IMODE(p.stat().st_mode) for p in (tmp_path / "a.json", tmp_path / "a.parquet", gen)} == {0o600}
        os.umask(0o022)
        monkeypatch.setattr(rio, "_UMASK", None)
        rio.atomic_write_bytes(tmp_path / "a.json", b"{}")  # replaced: the new file's mode
        assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o644
    finally:
        os.umask(old)
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left


def test_the_umask_is_read_without_changing_it():
    before = os.umask(0o027)
    try:
        assert rio._read_umask() == 0o027
        assert os.umask(0o027) == 0o027  # still what it was
    finally:
        os.umask(before)
