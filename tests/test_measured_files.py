"""Readers of measured files: formats, header blocks, units, sample rate, missing values, bad files.

Every file is generated here from known arrays (tests/measured_files.py); a read must give the
arrays back in SI units, and every bad file must raise rths's InputFileError naming the file
and, in text files, the line.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from measured_files import write_mat, write_parquet, write_text

from rths.errors import InputFileError
from rths.measured.files import DataSpec, read_measured, read_table, split_unit

FS = 1000.0


def _arrays(n=200, seed=1):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    d = 0.005 * np.sin(2 * np.pi * 2 * t)
    dm = d + 1e-5 * rng.standard_normal(n)
    dc = 1.1 * d
    f = 300.0 * np.cos(2 * np.pi * 2 * t)
    return t, d, dc, dm, f


def _mm_csv(path, n=200, **kw):
    t, d, dc, dm, f = _arrays(n)
    cols = {"Time [s]": t, "Target [mm]": 1e3 * d, "Command [mm]": 1e3 * dc, "Measured [mm]": 1e3 * dm,
            "Force [kN]": 1e-3 * f}
    return write_text(path, cols, **kw), (t, d, dc, dm, f)


def test_csv_with_header_block_in_mm_reads_back_in_metres(tmp_path):
    path, (t, d, dc, dm, f) = _mm_csv(tmp_path / "rig.csv", fs=FS)
    rec = read_measured(path, need=("desired", "measured"), optional=("command", "force"))
    assert rec.fs == FS
    assert rec.info["sample_rate_from"].startswith("header line 5")
    np.testing.assert_allclose(rec.signals["desired"], d, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(rec.signals["measured"], dm, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(rec.signals["command"], dc, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(rec.signals["force"], f, rtol=1e-14, atol=1e-12)
    assert rec.info["units"]["measured"].startswith("mm")
    assert rec.info["units"]["force"].startswith("kN")


@pytest.mark.parametrize("delimiter", ["\t", ";", " "])
def test_text_exports_with_other_delimiters_and_a_units_line(tmp_path, delimiter):
    t, d, dc, dm, f = _arrays()
    path = write_text(tmp_path / "rig.txt", {"t": t, "d": d, "dm": dm}, delimiter=delimiter,
                      units_row=["s", "m", "m"])
    rec = read_measured(path)
    assert rec.fs == pytest.approx(FS, rel=1e-9)
    np.testing.assert_array_equal(rec.signals["measured"], dm)
    assert "units line" in rec.info["units"]["measured"]


def test_decimal_comma_with_semicolons(tmp_path):
    t, d, dc, dm, f = _arrays(50)
    lines = ["Sample rate: 1000 Hz", "d [mm];dm [mm]"] + [f"{1e3 * a:.6f};{1e3 * b:.6f}".replace(".", ",")
                                                        for a, b in zip(d, dm)]
    path = tmp_path / "eu.csv"
    path.write_text("\n".join(lines) + "\n")
    rec = read_measured(path)
    np.testing.assert_allclose(rec.signals["measured"], np.round(1e3 * dm, 6) * 1e-3, rtol=1e-12, atol=1e-15)


def test_mat_and_parquet_in_metres_are_exact(tmp_path):
    t, d, dc, dm, f = _arrays()
    m = read_measured(write_mat(tmp_path / "rig.mat", {"d_m": d, "dm_m": dm}, fs=FS))
    np.testing.assert_array_equal(m.signals["measured"], dm)
    assert m.fs == FS and "variable 'fs'" in m.info["sample_rate_from"]
    p = read_measured(write_parquet(tmp_path / "rig.parquet", {"t_s": t, "d_m": d, "dm_m": dm}))
    np.testing.assert_array_equal(p.signals["desired"], d)
    assert p.fs == pytest.approx(FS, rel=1e-9)


def test_mat_matrix_and_struct_columns(tmp_path):
    import scipy.io

    t, d, dc, dm, f = _arrays()
    scipy.io.savemat(tmp_path / "m.mat", {"data": np.column_stack([d, dm]), "rig": {"force": f}, "dt": 1 / FS,
                                          "units": "m"})
    rec = read_measured(tmp_path / "m.mat", DataSpec(columns={"desired": "data(1)", "measured": "data(2)",
                                                              "force": "rig.force"}, force_units="N"))
    np.testing.assert_array_equal(rec.signals["measured"], dm)
    np.testing.assert_array_equal(rec.signals["force"], f)
    assert rec.fs == pytest.approx(FS)


def test_columns_by_name_without_unit_and_by_number(tmp_path):
    path, (t, d, dc, dm, f) = _mm_csv(tmp_path / "rig.csv")
    rec = read_measured(path, DataSpec(columns={"desired": "target", "measured": 4}))
    np.testing.assert_allclose(rec.signals["measured"], dm, rtol=1e-14, atol=1e-18)


def test_resample_to_the_controller_rate(tmp_path):
    t = np.arange(4096) / 2048.0
    x = 0.005 * np.sin(2 * np.pi * 2 * t)
    rec = read_measured(write_parquet(tmp_path / "r.parquet", {"t_s": t, "d_m": x, "dm_m": x}),
                        DataSpec(resample_hz=1024))
    assert rec.fs == 1024 and rec.n == 2048
    # the FIR's passband ripple
    np.testing.assert_allclose(rec.signals["measured"][10:-10], x[::2][10:-10], atol=2e-5 * 0.005)


def test_gaps_are_refused_or_interpolated(tmp_path):
    t, d, dc, dm, f = _arrays()
    dm = dm.copy()
    dm[50:53] = np.nan
    path = write_text(tmp_path / "gap.csv", {"t [s]": t, "d [m]": d, "dm [m]": dm})
    with pytest.raises(InputFileError) as exc:
        read_measured(path)
    assert exc.value.line == 5 + 50 + 1  # header block (4 lines), names, then sample 50
    assert "3 samples long" in str(exc.value)
    rec = read_measured(path, DataSpec(gaps="interpolate"))
    np.testing.assert_allclose(rec.signals["measured"][50:53], np.interp([50, 51, 52], [49, 53], [dm[49], dm[53]]))
    with pytest.raises(InputFileError, match="longer than max_gap_samples"):
        read_measured(path, DataSpec(gaps="interpolate", max_gap_samples=2))


def test_unequal_lengths_are_refused_or_trimmed(tmp_path):
    t, d, dc, dm, f = _arrays()
    path = write_text(tmp_path / "short.csv", {"t [s]": t, "d [m]": d, "dm [m]": dm[:150]})
    with pytest.raises(InputFileError, match="unequal lengths") as exc:
        read_measured(path)
    assert exc.value.line == 5 + 150 + 1
    rec = read_measured(path, DataSpec(lengths="trim"))
    assert rec.n == 150
    mat = write_mat(tmp_path / "short.mat", {"d_m": d, "dm_m": dm[:150]}, fs=FS)
    with pytest.raises(InputFileError, match="unequal lengths.*sample 150"):
        read_measured(mat)


def test_nonuniform_time_is_refused_or_resampled(tmp_path):
    t, d, dc, dm, f = _arrays()
    t2 = np.delete(t, 100)  # a dropped sample
    path = write_text(tmp_path / "drop.csv", {"t [s]": t2, "d [m]": np.delete(d, 100), "dm [m]": np.delete(dm, 100)})
    with pytest.raises(InputFileError, match="non-uniform sampling") as exc:
        read_measured(path)
    assert exc.value.line == 5 + 100 + 1
    rec = read_measured(path, DataSpec(nonuniform="resample", sample_rate_hz=FS))
    assert rec.n == 200
    np.testing.assert_allclose(rec.signals["desired"][100], 0.5 * (d[99] + d[101]))


def test_printed_time_rounding_is_not_jitter(tmp_path):
    n = 300
    t = np.round(np.arange(n) / 2048.0, 4)  # 4 decimals of a 0.488 ms step
    x = np.sin(np.arange(n) / 50)
    path = write_text(tmp_path / "r.csv", {"time [s]": t, "d [m]": x, "dm [m]": x})
    assert read_measured(path).fs == pytest.approx(2048, rel=1e-3)


# ----------------------------------------------------------------------------------------------
# bad files: rths's error, the file and the line


def _err(path, spec=None, **kw):
    with pytest.raises(InputFileError) as exc:
        read_measured(path, DataSpec() if spec is None else spec, **kw)
    assert str(path) in str(exc.value)
    return exc.value


def test_wrong_column_names_the_names_line(tmp_path):
    path, _ = _mm_csv(tmp_path / "rig.csv")
    e = _err(path, DataSpec(columns={"measured": "lvdt"}))
    assert e.line == 5 and "no column 'lvdt'" in str(e) and "'Measured [mm]'" in str(e)
    e = _err(path, DataSpec(columns={"measured": 9}))
    assert e.line == 5 and "column number 9" in str(e)


def test_text_in_numbers(tmp_path):
    path, _ = _mm_csv(tmp_path / "rig.csv")
    lines = path.read_text().splitlines()
    lines[40] = lines[40].replace(lines[40].split(",")[3], "12.3abc")
    path.write_text("\n".join(lines) + "\n")
    e = _err(path)
    assert e.line == 41 and "expected a number, found '12.3abc'" in str(e)


def test_a_repeated_header_inside_the_data(tmp_path):
    path, _ = _mm_csv(tmp_path / "rig.csv")
    lines = path.read_text().splitlines()
    lines.insert(60, lines[4])
    path.write_text("\n".join(lines) + "\n")
    e = _err(path)
    assert e.line == 61


@pytest.mark.parametrize("value", ["0", "-1000", "abc"])
def test_zero_negative_or_text_sample_rate_in_the_header(tmp_path, value):
    path = write_text(tmp_path / "r.csv", {"d [m]": [0.0, 1.0, 2.0], "dm [m]": [0.0, 1.0, 2.0]},
                      extra_header=[f"Sample rate: {value} Hz"])
    e = _err(path)
    assert e.line == 5 and "sample rate" in str(e)


@pytest.mark.parametrize("line, fs", [("Sampling frequency [kHz]: 2.048", 2048.0), ("dt = 0.5 ms", 2000.0),
                                      ("# fs: 1024", 1024.0), ("Scan rate\t4000 Hz", 4000.0)])
def test_header_sample_rate_forms(tmp_path, line, fs):
    path = write_text(tmp_path / "r.csv", {"d [m]": [0.0, 1.0, 2.0], "dm [m]": [0.0, 1.0, 2.0]}, extra_header=[line])
    assert read_measured(path).fs == fs


def test_time_that_does_not_increase(tmp_path):
    t, d, dc, dm, f = _arrays()
    t = t.copy()
    t[30] = t[29]
    e = _err(write_text(tmp_path / "r.csv", {"t [s]": t, "d [m]": d, "dm [m]": dm}))
    assert e.line == 5 + 30 + 1 and "time must increase" in str(e)


def test_conflicting_sample_rates(tmp_path):
    path, _ = _mm_csv(tmp_path / "rig.csv", fs=2048)
    e = _err(path)
    assert e.line == 5 and "2048" in str(e) and "time column" in str(e)
    path, _ = _mm_csv(tmp_path / "rig2.csv")
    assert "1000" in str(_err(path, DataSpec(sample_rate_hz=500)))


def test_no_sample_rate_and_no_units(tmp_path):
    d = np.arange(5.0)
    assert "no sample rate" in str(_err(write_text(tmp_path / "a.csv", {"d [m]": d, "dm [m]": d}, header=False)))
    e = _err(write_text(tmp_path / "b.csv", {"t": d, "d": d, "dm": d}, header=False))
    assert "no unit found" in str(e) and "--units" in str(e) and e.line == 1
    e = _err(write_text(tmp_path / "c.csv", {"t": d, "d [mm]": d, "dm [m]": d}, header=False),
             DataSpec(units="mm"))
    assert "says m" in str(e)
    assert "not supported" in str(_err(write_text(tmp_path / "e.csv", {"t": d, "d [cm]": d, "dm [cm]": d})))


def test_ambiguous_columns_ask_for_a_mapping(tmp_path):
    d = np.arange(5.0)
    e = _err(write_text(tmp_path / "a.csv", {"t [s]": d, "d [m]": d, "x [m]": d, "y [m]": d}))
    assert "several columns could be the measured one" in str(e) and "--column measured=" in str(e)


def test_unreadable_formats(tmp_path):
    (tmp_path / "v73.mat").write_bytes(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, HDF5 schema 1.00 ." + b"\0" * 200)
    assert "v7.3" in str(_err(tmp_path / "v73.mat"))
    (tmp_path / "junk.mat").write_bytes(b"not a mat file at all" * 10)
    assert "MATLAB" in str(_err(tmp_path / "junk.mat"))
    (tmp_path / "junk.parquet").write_bytes(b"PAR1 nonsense")
    assert "Parquet" in str(_err(tmp_path / "junk.parquet"))
    write_parquet(tmp_path / "s.parquet", {"d_m": [0.0, 1.0]})
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"d_m": [0.0, 1.0], "dm_m": ["a", "b"]}), tmp_path / "s.parquet")
    assert "non-numeric" in str(_err(tmp_path / "s.parquet", DataSpec(sample_rate_hz=10)))
    (tmp_path / "x.xlsx").write_bytes(b"PK")
    assert "unknown file type" in str(_err(tmp_path / "x.xlsx"))
    assert "file not found" in str(_err(tmp_path / "missing.csv"))
    (tmp_path / "empty.csv").write_text("")
    assert "no data lines" in str(_err(tmp_path / "empty.csv"))


def test_split_unit():
    assert split_unit("Disp [mm]") == ("Disp", "mm")
    assert split_unit("Force (kN)") == ("Force", "kN")
    assert split_unit("dm_m") == ("dm", "m")
    assert split_unit("x in mm") == ("x", "mm")
    assert split_unit("Measured") == ("Measured", None)


# ----------------------------------------------------------------------------------------------
# property-based: every input loads or raises rths's error

_ALPHABET = st.sampled_from(list("0123456789.,;\t -+eE#%:[]()\"\n") + ["nan", "NaN", "inf", "mm", "m", "Hz", "kN",
                                                                      "t", "d", "dm", "Sample rate", "time",
                                                                      "\r\n", "abc", "1e400", "µ"])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_ALPHABET, max_size=200).map("".join), st.sampled_from(["auto", "m", "mm"]),
       st.sampled_from([None, 100.0]))
def test_any_text_loads_or_raises_rths_error(tmp_path_factory, text, units, fs):
    path = tmp_path_factory.mktemp("fuzz") / "f.csv"
    path.write_text(text, encoding="utf-8")
    try:
        rec = read_measured(path, DataSpec(units=units, sample_rate_hz=fs), need=("measured",))
    except InputFileError as exc:
        assert str(path) in str(exc)
        return
    assert rec.fs > 0 and rec.n >= 2 and np.all(np.isfinite(rec.signals["measured"]))


@settings(max_examples=100, deadline=None)
@given(st.binary(max_size=600), st.sampled_from(["f.mat", "f.parquet", "f.txt"]))
def test_any_bytes_load_or_raise_rths_error(tmp_path_factory, blob, name):
    path = tmp_path_factory.mktemp("fuzzb") / name
    path.write_bytes(blob)
    try:
        read_table(path)
    except InputFileError:
        pass


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=2, max_size=40),
       st.sampled_from([",", "\t", ";", " "]), st.sampled_from(["m", "mm"]), st.booleans(),
       st.sampled_from([100.0, 1024.0, 4000.0]))
def test_round_trip_of_generated_text(tmp_path_factory, values, delimiter, unit, header, fs):
    x = np.asarray(values)
    names = (f"d_{unit}", f"dm_{unit}") if delimiter == " " else (f"d [{unit}]", f"dm [{unit}]")
    path = write_text(tmp_path_factory.mktemp("rt") / "r.csv", {names[0]: x, names[1]: -x},
                      fs=fs, header=header, delimiter=delimiter)
    rec = read_measured(path)
    scale = 1e-3 if unit == "mm" else 1.0
    np.testing.assert_allclose(rec.signals["measured"], -x * scale, rtol=1e-15, atol=0)
    assert rec.fs == fs
