"""Ground-motion records (rths.ground_motions): readers, scaling, resampling, synthetic records.

The three benchmark records ship with rths (``rths/data/ground_motions/``, read by
:func:`builtin_record`); MATLAB and AT2 versions are written into a temporary folder from that
data, so every reader is tested on the real records.
"""

import hashlib
from pathlib import Path

import numpy as np
import pytest
import scipy.io
import scipy.signal
from pydantic import TypeAdapter, ValidationError

from rths.errors import ConfigError, InputFileError
from rths.ground_motions import (
    BUILTIN_RECORDS,
    BuiltinRecordSpec,
    FileRecordSpec,
    G,
    GroundMotion,
    RecordSpec,
    SyntheticRecordSpec,
    builtin_catalog,
    builtin_data,
    builtin_digest,
    builtin_manifest,
    builtin_record,
    kanai_tajimi_envelope,
    load_record,
    read_at2_record,
    read_csv_record,
    read_mat_record,
    read_record,
    resample,
    scale_by,
    scale_to_pga,
    synthetic_record,
)

# the records' table (rths/data/ground_motions/README.md, the RTHS benchmark's README):
# name, benchmark MATLAB variable, dt [s], points, duration [s], PGA [m/s^2], PGA [g]
RECORDS = [
    ("el_centro", "ElCentroAccel", 0.02, 2060, 41.18, 3.1349, 0.3196),
    ("kobe", "KobeAccel", 0.01, 5095, 50.94, 6.3298, 0.6452),
    ("morgan_hill", "MorganAccel", 0.005, 7995, 39.97, 2.3892, 0.2435),
]
record_ids = [r[0] for r in RECORDS]


def write_mat(path, gm, variable):
    """A benchmark-style MATLAB file: one 2 x N double array [t; a]."""
    scipy.io.savemat(path, {variable: np.vstack([gm.t, gm.accel])})
    return path


def write_at2(path, gm, form="west2", per_line=5, fmt="%.16E", newline="\r\n", g=G):
    """A PEER NGA AT2 file of ``gm`` (uniform step) in g, ``per_line`` values a row, ragged end."""
    npts, dt = len(gm), gm.dt
    head4 = {
        "west2": f"NPTS= {npts:5d}, DT= {dt:9.4f} SEC",
        "old": f"{npts}    {dt:.4f}    NPTS, DT",
        "west2_lower_nocomma": f"npts={npts} dt={dt:.4f} sec",
        "old_nocomma": f"  {npts}  {dt:.4f}  npts dt",
    }[form]
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD", f"TEST RECORD {gm.name}, 000",
             "ACCELERATION TIME SERIES IN UNITS OF G", head4]
    values = gm.accel / g
    for i in range(0, npts, per_line):
        lines.append("  " + "  ".join(fmt % v for v in values[i:i + per_line]))
    Path(path).write_bytes((newline.join(lines) + newline).encode("ascii"))
    return path


def err_text(excinfo):
    return str(excinfo.value)


# ----------------------------------------------------------------------------------------------
# the built-in records
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name, var, dt, npts, duration, pga, pga_g", RECORDS, ids=record_ids)
def test_builtin_records_match_table_and_manifest(tmp_path, name, var, dt, npts, duration, pga, pga_g):
    """PGA, dt, point count and duration as in the records' table; the manifest's dt, source and
    sha256 match the shipped file; a MATLAB file written from the data reads back bit for bit."""
    c = builtin_record(name)
    entry = builtin_manifest()[name]
    m = read_mat_record(write_mat(tmp_path / f"{var}NoScaling.mat", c, var))
    m_named = read_mat_record(tmp_path / f"{var}NoScaling.mat", variable=var)
    for gm in (c, m, m_named):
        assert len(gm) == npts
        assert gm.dt == pytest.approx(dt, rel=1e-9) == entry["dt_s"]
        assert gm.duration_s == pytest.approx(duration, abs=1e-9)
        assert gm.pga == pytest.approx(pga, abs=5e-5)
        assert gm.pga_in_g() == pytest.approx(pga_g, abs=5e-5)
        assert gm.t[0] == 0.0
        assert np.all(np.diff(gm.t) == pytest.approx(dt, rel=1e-9))
    assert c.name == name and var.removesuffix("Accel") in c.source and "RTHS benchmark" in c.source
    np.testing.assert_array_equal(c.t, m.t)
    np.testing.assert_array_equal(c.accel, m.accel)
    np.testing.assert_array_equal(m.accel, m_named.accel)
    # each record ends with 5 s of zeros (README)
    assert np.all(c.accel[c.t > duration - 5.0 + 1e-9] == 0.0)
    # the manifest describes the shipped bytes; the run identity's digest is their sha256
    data = builtin_data(name)
    assert hashlib.sha256(data).hexdigest() == entry["sha256"]
    assert builtin_digest(name) == entry["sha256"][:16]
    assert entry["file"] == f"{name}.csv" and entry["units"] == {"time": "s", "acceleration": "m/s^2"}
    assert data.startswith(b"time_s,accel_m_s2\n")
    # the same bytes as a file record give the same record
    (tmp_path / "copy.csv").write_bytes(data)
    f = read_record(tmp_path / "copy.csv")
    np.testing.assert_array_equal(f.t, c.t)
    np.testing.assert_array_equal(f.accel, c.accel)


def test_builtin_catalog_and_names():
    assert BUILTIN_RECORDS == ("el_centro", "kobe", "morgan_hill") == tuple(r[0] for r in RECORDS)
    cat = builtin_catalog()
    assert "Silva et al. (2020)" in cat["reference"] and cat["units"]["acceleration"] == "m/s^2"
    assert set(cat["records"]) == set(BUILTIN_RECORDS)
    for bad in ("el_centr", "", "El_Centro", "../kobe", None, 3):
        with pytest.raises(ConfigError, match="expected one of el_centro, kobe, morgan_hill"):
            builtin_record(bad)
    # the shipped arrays cannot be changed through the cache
    with pytest.raises(ValueError):
        builtin_record("kobe").accel[0] = 1.0


AT2_FORMS = [  # (4th header line form, values a line, trailing samples dropped)
    ("west2", 5, 2),                 # every record has a multiple of 5 points: drop 2 -> ragged end
    ("old", 5, 3),
    ("west2", 5, 0),                 # full rows
    ("west2_lower_nocomma", 8, 0),
    ("old_nocomma", 7, 1),
]


@pytest.mark.parametrize("form, per_line, drop", AT2_FORMS, ids=[f"{f}-{p}-{d}" for f, p, d in AT2_FORMS])
@pytest.mark.parametrize("csv_name", [r[0] for r in RECORDS], ids=record_ids)
def test_at2_matches_csv(tmp_path, csv_name, form, per_line, drop):
    """An AT2 written from the CSV (g, %.16E, CRLF, ragged last row) reads back to round-off."""
    full = builtin_record(csv_name)
    n = len(full) - drop
    c = GroundMotion(full.name, full.t[:n], full.accel[:n], full.source)
    p = write_at2(tmp_path / (Path(csv_name).stem + ".AT2"), c, form=form, per_line=per_line)
    raw = p.read_bytes()
    assert raw.count(b"\r\n") == 4 + -(-n // per_line)
    assert raw.splitlines()[-1].count(b"E") == (n % per_line or per_line)
    a = read_at2_record(p)
    assert len(a) == n
    assert a.dt == pytest.approx(c.dt, rel=1e-12)
    np.testing.assert_allclose(a.t, c.t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.accel, c.accel, rtol=0, atol=1e-14 * c.pga)
    assert a.pga == pytest.approx(c.pga, rel=1e-14)
    # dispatch by extension, case-insensitive
    np.testing.assert_array_equal(read_record(p).accel, a.accel)


def test_at2_ragged_rows_and_fortran_forms(tmp_path):
    """Rows of different counts, '.0100'-style numbers, a D exponent and LF endings all read."""
    text = ("PEER\nEVENT\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=     7, DT=   .0100 SEC\n"
            "  .1000000E+00 -.2000000E+00\n"
            "  0.3  4.0D-01  -5e-1 \n"
            "\n"
            " .6 ,  -0.7\n")
    p = tmp_path / "rec.at2"
    p.write_text(text)
    gm = read_at2_record(p)
    np.testing.assert_allclose(gm.accel / G, [0.1, -0.2, 0.3, 0.4, -0.5, 0.6, -0.7], rtol=1e-15)
    np.testing.assert_allclose(gm.t, np.arange(7) * 0.01, rtol=1e-15)
    assert gm.name == "rec"


def test_read_record_dispatch(tmp_path):
    """read_record picks the reader by extension; .mat with and without the variable name."""
    (tmp_path / "el_centro.csv").write_bytes(builtin_data("el_centro"))
    a = read_record(tmp_path / "el_centro.csv")
    write_mat(tmp_path / "ElCentroAccelNoScaling.MAT", a, "ElCentroAccel")
    b = read_record(tmp_path / "ElCentroAccelNoScaling.MAT")
    c = read_record(str(tmp_path / "ElCentroAccelNoScaling.MAT"), variable="ElCentroAccel")
    np.testing.assert_array_equal(a.accel, b.accel)
    np.testing.assert_array_equal(b.accel, c.accel)


# ----------------------------------------------------------------------------------------------
# bad input: every error is an InputFileError naming the file (and the line where there is one)
# ----------------------------------------------------------------------------------------------


CSV_BAD = [
    ("empty", "", "empty", None),
    ("blank_lines_only", "\n\n  \n", "empty", None),
    ("header_only", "time_s,accel_m_s2\n", "at least 2 samples", None),
    ("one_sample", "time_s,accel_m_s2\n0,1.0\n", "at least 2 samples", None),
    ("non_numeric", "time_s,accel_m_s2\n0,0.0\n0.02,0.1\n0.04,abc\n0.06,0.2\n", "'abc'", 4),
    ("non_numeric_first_line", "0,abc\n0.02,0.1\n0.04,0.2\n", "'abc'", 1),
    ("non_numeric_time", "time_s,accel_m_s2\n0,0.0\nx,0.1\n", "'x'", 3),
    ("nan", "time_s,accel_m_s2\n0,0.0\n0.02,nan\n0.04,0.1\n", "finite", 3),
    ("inf", "time_s,accel_m_s2\n0,0.0\n0.02,0.1\ninf,0.1\n", "finite", 4),
    ("repeated_time", "time_s,accel_m_s2\n0,0.0\n0.02,0.1\n0.02,0.2\n", "time must increase", 4),
    ("decreasing_time", "time_s,accel_m_s2\n0,0.0\n0.04,0.1\n0.02,0.2\n", "time must increase", 4),
    ("three_columns", "time_s,accel_m_s2\n0,0.0,1\n", "expected 2 columns", 2),
    ("one_column", "time_s,accel_m_s2\n0,0.0\n0.02\n", "expected 2 columns", 3),
]


@pytest.mark.parametrize("label, text, expect, line", CSV_BAD, ids=[c[0] for c in CSV_BAD])
def test_csv_errors(tmp_path, label, text, expect, line):
    p = tmp_path / f"{label}.csv"
    p.write_text(text)
    with pytest.raises(InputFileError) as ei:
        read_csv_record(p)
    msg = err_text(ei)
    assert str(p) in msg and expect in msg
    assert ei.value.line == line
    if line is not None:
        assert f"{p}:{line}:" in msg
    with pytest.raises(InputFileError):  # the dispatcher raises the same
        read_record(p)


def test_csv_header_and_blank_lines_accepted(tmp_path):
    p = tmp_path / "ok.csv"
    p.write_text("time_s,accel_m_s2\n\n0.5,1\n0.6,-2,\n\n0.7,0\n")
    gm = read_csv_record(p)
    np.testing.assert_array_equal(gm.t, [0.5, 0.6, 0.7])
    np.testing.assert_array_equal(gm.accel, [1.0, -2.0, 0.0])
    assert gm.pga == 2.0


def _at2(head4="NPTS=     4, DT=   .0100 SEC", body="  .1 .2 .3\n  .4\n",
         head3="ACCELERATION TIME SERIES IN UNITS OF G"):
    return f"PEER NGA STRONG MOTION DATABASE RECORD\nEVENT, STATION, 000\n{head3}\n{head4}\n{body}"


AT2_BAD = [
    ("empty", "", "empty", None),
    ("short_header", "PEER\nEVENT\n", "expected 4 PEER header lines", 2),
    ("npts_too_many", _at2("NPTS=     5, DT=   .0100 SEC"), "NPTS = 5, found 4 values", 4),
    ("npts_too_few_old", _at2("3   0.0100   NPTS, DT"), "NPTS = 3, found 4 values", 4),
    ("bad_header_line", _at2("NUMBER OF POINTS 4"), "4th header line", 4),
    ("bad_dt", _at2("NPTS=     4, DT=   -.01 SEC"), "DT > 0", 4),
    ("non_numeric", _at2(body="  .1 .2\n  .3 abc\n"), "'abc'", 6),
    ("nan_value", _at2(body="  .1 .2 .3\n  nan\n"), "finite", 6),
    ("velocity", _at2(head3="VELOCITY TIME SERIES IN UNITS OF CM/S"), "acceleration", 3),
]


@pytest.mark.parametrize("label, text, expect, line", AT2_BAD, ids=[c[0] for c in AT2_BAD])
def test_at2_errors(tmp_path, label, text, expect, line):
    p = tmp_path / f"{label}.AT2"
    p.write_bytes(text.replace("\n", "\r\n").encode())
    with pytest.raises(InputFileError) as ei:
        read_record(p)
    msg = err_text(ei)
    assert str(p) in msg and expect in msg
    assert ei.value.line == line
    if line is not None:
        assert f"{p}:{line}:" in msg


def test_mat_errors(tmp_path):
    t = np.arange(5) * 0.01
    a = np.array([0.0, 1.0, -2.0, 0.5, 0.0])
    cases = {
        "wrong_shape": ({"rec": np.vstack([t, a, a])}, None, "2 x N"),
        "transposed": ({"rec": np.vstack([t, a]).T}, None, "2 x N"),
        "nan": ({"rec": np.vstack([t, np.where(t == 0.02, np.nan, a)])}, None, "column 3 of 5"),
        "non_increasing": ({"rec": np.vstack([np.array([0, 0.01, 0.01, 0.03, 0.04]), a])}, None,
                           "time must increase"),
        "two_variables": ({"x": np.vstack([t, a]), "y": np.vstack([t, a])}, None, "['x', 'y']"),
        "missing_variable": ({"x": np.vstack([t, a])}, "ElCentroAccel", "'ElCentroAccel' not found"),
    }
    for label, (content, var, expect) in cases.items():
        p = tmp_path / f"{label}.mat"
        scipy.io.savemat(p, content)
        with pytest.raises(InputFileError) as ei:
            read_record(p, variable=var)
        msg = err_text(ei)
        assert str(p) in msg and expect in msg, (label, msg)
    p = tmp_path / "garbage.mat"
    p.write_bytes(b"this is not a MATLAB file at all" * 10)
    with pytest.raises(InputFileError, match="garbage.mat"):
        read_mat_record(p)
    ok = tmp_path / "ok.mat"
    scipy.io.savemat(ok, {"rec": np.vstack([t, a])})
    gm = read_mat_record(ok)
    np.testing.assert_array_equal(gm.accel, a)
    assert gm.pga == 2.0


def test_unknown_extension_and_missing_file(tmp_path):
    p = tmp_path / "record.txt"
    p.write_text("0 0\n0.01 1\n")
    with pytest.raises(InputFileError) as ei:
        read_record(p)
    msg = err_text(ei)
    assert str(p) in msg and "'.txt'" in msg
    for form in (".csv", ".mat", ".at2"):
        assert form in msg
    with pytest.raises(InputFileError, match="no extension"):
        read_record(tmp_path / "record")
    for name in ("nope.csv", "nope.AT2", "nope.mat"):
        missing = tmp_path / name
        with pytest.raises(InputFileError) as ei:
            read_record(missing)
        assert str(missing) in err_text(ei) and "not found" in err_text(ei)
    with pytest.raises(InputFileError, match="not found"):
        read_csv_record(tmp_path / "nope.csv")
    with pytest.raises(InputFileError, match="only to .mat"):
        q = tmp_path / "ok.csv"
        q.write_text("0,0\n1,1\n")
        read_record(q, variable="x")


# ----------------------------------------------------------------------------------------------
# scaling
# ----------------------------------------------------------------------------------------------


def _toy(a, dt=0.01, t0=0.0, name="toy"):
    a = np.asarray(a, dtype=float)
    return GroundMotion(name, t0 + np.arange(len(a)) * dt, a, None)


def test_scale_to_pga_el_centro():
    gm = builtin_record("el_centro")
    s = scale_to_pga(gm, 0.4)
    assert s.pga == pytest.approx(0.4 * 9.81, rel=1e-15)
    assert s.pga_in_g() == pytest.approx(0.4, rel=1e-15)
    np.testing.assert_allclose(s.accel, gm.accel * (0.4 * 9.81 / 3.134930197183131), rtol=1e-14)
    np.testing.assert_array_equal(s.t, gm.t)
    assert s.name == gm.name and s.source == gm.source
    assert gm.pga == pytest.approx(3.1349, abs=5e-5)  # the original is untouched
    assert scale_to_pga(gm, 0.4, g=10.0).pga == pytest.approx(4.0, rel=1e-15)


def test_scale_by_and_errors():
    gm = _toy([0.0, 1.0, -3.0, 2.0])
    np.testing.assert_array_equal(scale_by(gm, -2.0).accel, [0.0, -2.0, 6.0, -4.0])
    assert scale_to_pga(gm, 0.5).pga == pytest.approx(0.5 * G, rel=1e-15)
    with pytest.raises(InputFileError, match="all zeros"):
        scale_to_pga(_toy([0.0, 0.0, 0.0], name="quiet"), 0.4)
    for bad in (0.0, -0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="target PGA"):
            scale_to_pga(gm, bad)
    with pytest.raises(ValueError, match="scale factor"):
        scale_by(gm, float("nan"))
    with pytest.raises(ValueError):
        gm.accel[0] = 1.0  # read-only arrays


# ----------------------------------------------------------------------------------------------
# resampling
# ----------------------------------------------------------------------------------------------


def test_resample_exact_at_samples_and_linear_between(rng):
    """dt = 1/256 s onto 1024 Hz: every 4th grid point is a record sample, bit for bit; the three
    between are the linear interpolation at 1/4, 1/2, 3/4."""
    a = rng.standard_normal(257)
    gm = _toy(a, dt=1.0 / 256)
    x = resample(gm, 1024)
    assert x.dtype == np.float64 and len(x) == 1025
    np.testing.assert_array_equal(x[::4], a)
    for r in (1, 2, 3):
        w = r / 4
        np.testing.assert_allclose(x[r::4], (1 - w) * a[:-1] + w * a[1:], rtol=0, atol=1e-15)


def test_resample_el_centro_1024():
    """El Centro (0.02 s) onto 1024 Hz: floor(41.18 * 1024) + 1 samples; record samples at the
    common times (every 0.5 s) to round-off; elsewhere the linear interpolation."""
    gm = builtin_record("el_centro")
    x = resample(gm, 1024)
    assert len(x) == int(np.floor(41.18 * 1024)) + 1 == 42169
    np.testing.assert_allclose(x[::512], gm.accel[::25], rtol=0, atol=1e-12 * gm.pga)
    tk = np.arange(len(x)) / 1024
    j = np.minimum((tk / 0.02 + 1e-9).astype(int), len(gm) - 2)
    w = (tk - 0.02 * j) / 0.02
    np.testing.assert_allclose(x, (1 - w) * gm.accel[j] + w * gm.accel[j + 1], rtol=0, atol=1e-10 * gm.pga)
    assert np.max(np.abs(x)) <= gm.pga
    padded = resample(gm, 1024, pad_s=10.0)
    assert len(padded) == 42169 + 10240
    np.testing.assert_array_equal(padded[:42169], x)
    assert np.all(padded[42169:] == 0.0)


def test_resample_shift_duration_and_errors():
    gm = _toy([0.0, 1.0, 2.0, 1.0, 0.0], dt=0.25)  # t = 0 .. 1 s
    shifted = _toy([0.0, 1.0, 2.0, 1.0, 0.0], dt=0.25, t0=3.7)
    np.testing.assert_allclose(resample(shifted, 8), resample(gm, 8), atol=1e-14)
    np.testing.assert_allclose(resample(gm, 8), [0, 0.5, 1, 1.5, 2, 1.5, 1, 0.5, 0], atol=1e-15)
    np.testing.assert_allclose(resample(gm, 8, duration_s=0.5), [0, 0.5, 1, 1.5, 2], atol=1e-15)
    longer = resample(_toy([0.0, 1.0, 1.0], dt=0.5), 4, duration_s=2.0)
    np.testing.assert_allclose(longer, [0, 0.5, 1, 1, 1, 0, 0, 0, 0], atol=1e-15)  # at rest after the end
    assert len(resample(gm, 8, pad_s=0.5)) == 9 + 4
    for kwargs in ({"fs": 0}, {"fs": 8, "pad_s": -1}, {"fs": 8, "duration_s": 0}):
        with pytest.raises(ValueError):
            resample(gm, **kwargs)


# ----------------------------------------------------------------------------------------------
# synthetic records
# ----------------------------------------------------------------------------------------------


def test_synthetic_deterministic_and_scaled():
    a = synthetic_record(7)
    b = synthetic_record(7)
    c = synthetic_record(8)
    assert np.array_equal(a.accel, b.accel) and np.array_equal(a.t, b.t)
    assert not np.allclose(a.accel, c.accel)
    assert len(a) == 4001 and a.dt == pytest.approx(0.005, rel=1e-12)
    assert a.pga == pytest.approx(0.4 * 9.81, rel=1e-15)
    assert synthetic_record(7, pga_g=0.2).pga == pytest.approx(0.2 * 9.81, rel=1e-15)
    assert a.accel[0] == 0.0 and a.name == "synthetic-7" and "seed=7" in a.source
    # the envelope: quiet start, strong phase on [2, 10] s, decaying tail
    t = a.t
    peak_at = t[np.argmax(np.abs(a.accel))]
    assert 1.0 < peak_at < 14.0
    assert np.max(np.abs(a.accel[t > 17])) < 0.5 * a.pga


def test_synthetic_is_exact_zoh_kanai_tajimi():
    """A twin: scipy.signal.lsim on the Kanai-Tajimi filter with the noise held (interp=False)."""
    seed, dt, T, wg, zg = 3, 0.01, 6.0, 15.6, 0.6
    env = (1.0, 3.0, 0.5)
    gm = synthetic_record(seed, duration_s=T, dt=dt, omega_g=wg, zeta_g=zg, envelope=env)
    n = int(round(T / dt)) + 1
    w = np.random.default_rng(seed).standard_normal(n)
    sys = scipy.signal.lti([[0, 1], [-wg**2, -2 * zg * wg]], [[0], [-1]], [[-wg**2, -2 * zg * wg]], [[0]])
    t = np.arange(n) * dt
    _, y, _ = scipy.signal.lsim(sys, w, t, interp=False)
    ref = y * kanai_tajimi_envelope(t, *env)
    ref *= 0.4 * 9.81 / np.max(np.abs(ref))
    np.testing.assert_allclose(gm.accel, ref, rtol=0, atol=1e-9 * gm.pga)


def test_envelope_shape():
    t = np.array([0.0, 1.0, 2.0, 5.0, 10.0, 11.0])
    np.testing.assert_allclose(kanai_tajimi_envelope(t, 2.0, 10.0, 0.3),
                               [0.0, 0.25, 1.0, 1.0, 1.0, np.exp(-0.3)], rtol=1e-15)
    np.testing.assert_allclose(kanai_tajimi_envelope(t, 0.0, 0.0, 0.0), 1.0)


def test_synthetic_rejects_bad_arguments():
    for kwargs in ({"seed": -1}, {"seed": 1.5}, {"seed": True}, {"seed": 1, "dt": 0},
                   {"seed": 1, "dt": 30.0}, {"seed": 1, "envelope": (3.0, 2.0, 0.3)},
                   {"seed": 1, "zeta_g": -0.1}):
        with pytest.raises(ValueError):
            synthetic_record(**kwargs)


# ----------------------------------------------------------------------------------------------
# config models
# ----------------------------------------------------------------------------------------------

RECORD = TypeAdapter(RecordSpec)


def test_record_spec_file(tmp_path):
    records = tmp_path / "records"
    records.mkdir()
    (records / "el_centro.csv").write_bytes(builtin_data("el_centro"))
    write_mat(records / "KobeAccelNoScaling.mat", builtin_record("kobe"), "KobeAccel")
    spec = RECORD.validate_python({"type": "file", "path": "el_centro.csv"})
    assert isinstance(spec, FileRecordSpec)
    gm = load_record(spec, records)
    assert gm.name == "el_centro" and len(gm) == 2060
    named = load_record(RECORD.validate_python({"type": "file", "path": str(records / "KobeAccelNoScaling.mat"),
                                                "variable": "KobeAccel", "name": "kobe"}), tmp_path)
    assert named.name == "kobe" and named.pga == pytest.approx(6.3298, abs=5e-5)
    assert load_record(spec, records, name="dis1").name == "dis1"


def test_record_spec_builtin():
    spec = RECORD.validate_python({"builtin": "kobe"})
    assert isinstance(spec, BuiltinRecordSpec) and spec.builtin == "kobe"
    gm = load_record(spec)
    assert gm.name == "kobe" and len(gm) == 5095
    np.testing.assert_array_equal(gm.accel, builtin_record("kobe").accel)
    assert load_record(spec, name="dis2").name == "dis2"
    assert load_record(RECORD.validate_python({"builtin": "kobe", "name": "k"})).name == "k"
    # the digest of the shipped data is part of the spec's dump, so of every run's identity
    assert spec.model_dump(mode="json", exclude_defaults=True) == {"builtin": "kobe", "sha256": builtin_digest("kobe")}
    with pytest.raises(ValidationError) as ei:
        RECORD.validate_python({"builtin": "kob"})
    err = ei.value.errors()[0]
    assert err["loc"][-1] == "builtin" and "expected one of el_centro, kobe, morgan_hill" in err["msg"]
    for bad in ({"builtin": "kobe", "path": "x.csv"}, {"builtin": 3}, {"path": "x.csv"}, {"type": "builtin"},
                {"builtin": "kobe", "sha256": "0"}, "kobe"):
        with pytest.raises(ValidationError):
            RECORD.validate_python(bad)


def test_record_spec_missing_file_names_path_and_record(tmp_path):
    spec = RECORD.validate_python({"type": "file", "path": "records/gone.csv", "name": "quake"})
    with pytest.raises(InputFileError) as ei:
        load_record(spec, tmp_path)
    msg = err_text(ei)
    assert str(tmp_path / "records" / "gone.csv") in msg and "'quake'" in msg and "not found" in msg
    with pytest.raises(InputFileError, match="'dis2'"):
        load_record(spec, tmp_path, name="dis2")


def test_record_spec_synthetic_and_validation():
    spec = RECORD.validate_python({"type": "synthetic", "seed": 5, "duration_s": 10, "dt": 0.01,
                                   "omega_g": 12.0, "zeta_g": 0.5})
    assert isinstance(spec, SyntheticRecordSpec)
    gm = load_record(spec)
    ref = synthetic_record(5, duration_s=10, dt=0.01, omega_g=12.0, zeta_g=0.5)
    np.testing.assert_array_equal(gm.accel, ref.accel)
    bad = [
        {"type": "synthetic"},                                   # seed required
        {"type": "synthetic", "seed": -1},
        {"type": "synthetic", "seed": 1.5},
        {"type": "synthetic", "seed": 1, "dt": 0},
        {"type": "synthetic", "seed": 1, "duration_s": 1, "dt": 2},
        {"type": "synthetic", "seed": 1, "envelope": [5, 2, 0.3]},
        {"type": "synthetic", "seed": 1, "colour": "pink"},      # unknown key
        {"type": "file"},                                        # path required
        {"type": "file", "path": "a.csv", "variable": "x"},      # variable only for .mat
        {"type": "file", "path": "a.csv", "extra": 1},
        {"type": "wav", "path": "a.wav"},
    ]
    for raw in bad:
        with pytest.raises(ValidationError):
            RECORD.validate_python(raw)
    with pytest.raises(ValidationError) as ei:
        RECORD.validate_python({"type": "file", "path": "a.csv", "variable": "x"})
    assert ei.value.errors()[0]["loc"] == ("file", "variable")


def test_synthetic_record_length_is_bounded():
    """A synthetic record is generated sample by sample: a length beyond MAX_SYNTHETIC_SAMPLES is
    a validation error (with dt given or the default), not an exhausted memory."""
    from rths.ground_motions import MAX_SYNTHETIC_SAMPLES

    assert MAX_SYNTHETIC_SAMPLES == 1_000_000
    RECORD.validate_python({"type": "synthetic", "seed": 1, "duration_s": 0.999 * MAX_SYNTHETIC_SAMPLES * 0.005})
    for raw in ({"type": "synthetic", "seed": 1, "duration_s": 1e9},
                {"type": "synthetic", "seed": 1, "duration_s": 100.0, "dt": 1e-5}):
        with pytest.raises(ValidationError, match="samples; expected at most 1000000"):
            RECORD.validate_python(raw)
    with pytest.raises(ValueError, match="expected at most 1000000"):
        synthetic_record(1, duration_s=1e9)
