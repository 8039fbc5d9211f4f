"""Property tests of every file rths reads: signal and record files, identification results,
selections and stored run files either load or raise rths's own error naming the file."""

import json
import math

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers import fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from rths.errors import InputFileError
from rths.ground_motions import read_record
from rths.identification import load_identified_nominal, load_identified_scalar, load_identified_vector
from rths.results import store
from rths.signals import read_displacement_csv

PROPS = fuzz_settings(200)

CELL = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-10**20, 10**20).map(str),
                 st.text(max_size=6), st.sampled_from(["", "nan", "inf", "1e999", "1D-3", "time_s", "x", "\x00",
                                                       "NPTS= 3, DT= .01 SEC", "3 0.01 NPTS, DT", "1e-320"]))
TEXT_FILE = st.one_of(
    st.lists(st.lists(CELL, max_size=4).map(",".join), max_size=12).map("\n".join),
    st.binary(max_size=200).map(lambda b: b.decode("latin-1")),
)


def _loads_or_our_error(fn, path):
    try:
        fn(path)
    except InputFileError as exc:
        assert str(path) in str(exc)


@PROPS
@given(text=TEXT_FILE, crlf=st.booleans(), raw=st.binary(max_size=60))
def test_signal_and_record_text_files(tmp_path_factory, text, crlf, raw):
    folder = tmp_path_factory.mktemp("files")
    body = (text.replace("\n", "\r\n") if crlf else text).encode("utf-8", "surrogatepass") + raw
    for name in ("sig.csv", "rec.csv", "rec.at2", "rec.mat"):
        (folder / name).write_bytes(body)
    _loads_or_our_error(read_displacement_csv, folder / "sig.csv")
    for name in ("rec.csv", "rec.at2", "rec.mat"):
        _loads_or_our_error(read_record, folder / name)


@PROPS
@given(values=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=40),
       rows=st.integers(1, 3))
def test_mat_records_of_any_shape(tmp_path_factory, values, rows):
    import scipy.io

    folder = tmp_path_factory.mktemp("mat")
    arr = np.asarray(values, dtype=float)
    if len(arr) % rows == 0 and len(arr):
        arr = arr.reshape(rows, -1)
    scipy.io.savemat(folder / "r.mat", {"a": arr})
    _loads_or_our_error(read_record, folder / "r.mat")


JSON = st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=5),
                    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=12), c, max_size=5),
                    max_leaves=12)
SUMMARY = st.one_of(JSON, st.fixed_dictionaries({}, optional={
    "x0_kf": JSON, "x0_ls": JSON, "kfadc_theta0": JSON, "pe_delay_ms": JSON}))
MODEL_ROW = st.fixed_dictionaries({}, optional={
    "order": st.one_of(st.integers(0, 5), st.floats(), st.text(max_size=2), st.none()),
    "numerator": st.one_of(st.none(), st.lists(st.floats(), max_size=2)),
    "denominator": st.one_of(st.none(), st.lists(st.floats(), max_size=6)),
    "status": st.sampled_from(["ok", "weak", "failed", ""]),
})


@PROPS
@given(summary=SUMMARY, raw=st.one_of(st.none(), st.binary(max_size=40)),
       rows=st.lists(MODEL_ROW, max_size=4), order=st.integers(1, 4), parquet_raw=st.booleans())
def test_identification_results_of_any_shape(tmp_path_factory, summary, raw, rows, order, parquet_raw):
    folder = tmp_path_factory.mktemp("ident")
    f = folder / "summary.json"
    f.write_bytes(raw if raw is not None else json.dumps(summary).encode())
    for key in ("x0_kf", "x0_ls", "kfadc_theta0"):
        try:
            vec = load_identified_vector(folder, key)
            assert all(math.isfinite(v) for v in vec) and vec
        except InputFileError as exc:
            assert str(folder) in str(exc)
    try:
        assert math.isfinite(load_identified_scalar(folder, "pe_delay_ms"))
    except InputFileError as exc:
        assert str(folder) in str(exc)
    models = folder / "nominal_models.parquet"
    if parquet_raw:
        models.write_bytes(raw or b"PAR1 not really")
    else:
        cols = {k: [r.get(k) for r in rows] for k in ("order", "numerator", "denominator", "status")}
        try:
            pq.write_table(pa.table(cols), models)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            models.write_bytes(b"")
    try:
        num, den = load_identified_nominal(folder, order)
        assert len(den) == order + 1 and len(num) == 1
    except InputFileError as exc:
        assert str(folder) in str(exc)


@PROPS
@given(data=st.one_of(st.binary(max_size=300), JSON.map(lambda j: json.dumps(j).encode())))
def test_stored_run_files_of_any_content_are_never_trusted(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("runs")
    f = folder / "abc.json"
    f.write_bytes(data)
    rec = store.read_run(f)
    run = {"run_id": "abc", "identity": {}, "params": {"x": 1}}
    assert rec is None or store.reuse_verdict(rec, run, store.code_fingerprint(), True) is not None


def test_a_valid_run_file_round_trips_and_any_edit_breaks_it(tmp_path):
    run = {"run_id": "abc", "identity": {"study": "s"}, "params": {"x": 1.5}}
    result = {"status": "ok", "j2_nrms_pct": 1.25, "fail_time_s": float("nan")}
    f = tmp_path / "abc.json"
    f.write_bytes(store.encode_run(run, result, store.code_fingerprint()))
    rec = store.read_run(f)
    assert rec is not None and store.reuse_verdict(rec, run, store.code_fingerprint(), True) is None
    assert rec["result"]["j2_nrms_pct"] == 1.25 and math.isnan(rec["result"]["fail_time_s"])
    text = f.read_text()
    f.write_text(text.replace("1.25", "1.26"))
    assert store.read_run(f) is None
    assert store.reuse_verdict(rec, dict(run, params={"x": 2}), store.code_fingerprint(), True) == store.STALE_PARAMS


@pytest.mark.parametrize("content", [b"", b"{}", b"[]", b"null", b"\xff\xfe", b'{"axes": 3}', b'{"axes": {}}'])
def test_selection_files_of_the_wrong_shape(tmp_path, content):
    from rths.study.refs import _read_selection

    (tmp_path / "selection.json").write_bytes(content)
    with pytest.raises(InputFileError, match="selection.json"):
        _read_selection(tmp_path, "controllers.proposed.kp")
