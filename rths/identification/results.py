"""An identification's outputs (``rths identify``): the files it writes and the readers that
later studies' ``{from: ...}`` references use (every malformed file an InputFileError)."""



MODELS_FILE = "nominal_models.parquet"


USABLE = ("ok", "weak")  # statuses of a model that a tracking study may use


SUMMARY_FILE = "summary.json"


HISTORY_FILE = "identification.parquet"


FRF_FILE = "frequency_response.parquet"


def _results_dir(path):
    from pathlib import Path

    p = Path(path)
    return p.parent if p.is_file() else p


def load_identified_nominal(path, order):
    """(num, den) of ``order`` from an identification result (its folder or its models file)."""
    import pyarrow.parquet as pq

    from ..errors import InputFileError

    folder = _results_dir(path)
    f = folder / MODELS_FILE
    if not f.is_file():
        raise InputFileError(f, "identification result not found (expected the output folder of `rths identify`)")
    try:
        table = pq.read_table(f).to_pylist()
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types for a damaged file
        raise InputFileError(f, f"not a readable Parquet file ({exc})") from None
    for row in table:
        if type(row.get("order")) is int and row["order"] == order:
            if row.get("status") not in USABLE:
                raise InputFileError(f, f"the order-{order} model is not usable: {row.get('status')}: "
                                        f"{row.get('message')}")
            num, den = row.get("numerator"), row.get("denominator")
            if not (_numbers(num) and len(num) == 1 and _numbers(den) and len(den) == order + 1 and den[0] != 0
                    and num[0] != 0):
                raise InputFileError(f, f"malformed order-{order} row: expected numerator [b0] and {order + 1} finite "
                                        f"denominator coefficients, found {num!r}, {den!r}")
            return [float(v) for v in num], [float(v) for v in den]
    have = sorted(r.get("order") for r in table if type(r.get("order")) is int)
    raise InputFileError(f, f"no order-{order} model (has orders {have})")


def _numbers(values):
    """A non-empty list of finite real numbers (not booleans)."""
    import math

    return (isinstance(values, list) and len(values) > 0
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values))


def load_identified_summary(path):
    import json

    from ..errors import InputFileError

    f = _results_dir(path) / SUMMARY_FILE
    if not f.is_file():
        raise InputFileError(f, "identification summary not found (expected the output folder of `rths identify`)")
    try:
        summary = json.loads(f.read_bytes())
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise InputFileError(f, f"not valid JSON ({exc})") from None
    if not isinstance(summary, dict):
        raise InputFileError(f, f"expected a JSON object of identified quantities, found {type(summary).__name__}")
    return summary


def load_identified_vector(path, key):
    """A vector (``x0_kf``, ``x0_ls``, ``kfadc_theta0``) from an identification summary."""
    from ..errors import InputFileError

    summary = load_identified_summary(path)
    vec = summary.get(key)
    if not _numbers(vec):
        raise InputFileError(_results_dir(path) / SUMMARY_FILE, f"{key}: expected a list of numbers, found {vec!r}")
    return [float(v) for v in vec]


def write_identification(folder, data, fits, frf, summary, provenance: dict):
    """Write nominal_models.parquet, summary.json, identification.parquet, frequency_response.parquet."""
    import json
    from pathlib import Path

    import pyarrow as pa

    from ..results.io import atomic_write_bytes, atomic_write_parquet

    folder = Path(folder)
    meta = {f"rths.{k}": (v if isinstance(v, str) else json.dumps(v, sort_keys=True)) for k, v in provenance.items()}

    def write(name, table):
        atomic_write_parquet(folder / name, table, meta)

    flist = pa.list_(pa.float64())
    write(MODELS_FILE, pa.table({
        "order": pa.array([f.order for f in fits], pa.int64()),
        "numerator": pa.array([f.numerator for f in fits], flist),
        "denominator": pa.array([f.denominator for f in fits], flist),
        "fit_pct": pa.array([f.fit_pct for f in fits], pa.float64()),
        "inverse_coefficients": pa.array([f.inverse_coefficients for f in fits], flist),
        "rel_std_err": pa.array([f.rel_std_err for f in fits], flist),
        "frf_error_pct": pa.array([f.frf_error_pct for f in fits], pa.float64()),
        "frf_numerator": pa.array([f.frf_numerator for f in fits], flist),
        "frf_denominator": pa.array([f.frf_denominator for f in fits], flist),
        "status": pa.array([f.status for f in fits], pa.string()),
        "message": pa.array([f.message for f in fits], pa.string()),
        "nfev": pa.array([f.nfev for f in fits], pa.int64()),
    }))
    write(HISTORY_FILE, pa.table({"t_s": data.t, "u_m": data.u, "y_m": data.y, "force_n": data.force}))
    f, H, coh = frf
    write(FRF_FILE, pa.table({"f_hz": f, "H_real": H.real, "H_imag": H.imag, "coherence": coh}))
    body = dict(summary, provenance=provenance)
    atomic_write_bytes(folder / SUMMARY_FILE, json.dumps(body, indent=2, allow_nan=True).encode())


def load_identified_scalar(path, key):
    """A number (``pe_delay_ms``, ``delay_2hz_ms``) from an identification summary."""
    from ..errors import InputFileError

    value = load_identified_summary(path).get(key)
    if not _numbers([value]):
        raise InputFileError(_results_dir(path) / SUMMARY_FILE, f"{key}: expected a number, found {value!r}")
    return float(value)
