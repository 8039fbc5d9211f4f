"""Ground-acceleration records for virtual RTHS: readers, scaling, resampling, synthetic records.

A record is a :class:`GroundMotion`: time stamps ``t`` [s] and horizontal ground acceleration
``accel`` [m/s^2]. It is read from a file (:func:`read_record`: CSV, MATLAB ``.mat`` or PEER NGA
``.AT2``) or generated (:func:`synthetic_record`, Kanai-Tajimi filtered white noise), scaled to a
target PGA (:func:`scale_to_pga`, g = 9.81 m/s^2, model-spec "Defaults") and linearly
interpolated onto the controller grid ``t_k = k / f_s`` (:func:`resample`, model-spec 4.4).

The three records of the RTHS benchmark (El Centro, Kobe, Morgan Hill) ship with rths as package
data (``rths/data/ground_motions/``: the CSV files and ``records.json``, their manifest with source,
units, dt and sha256); :func:`builtin_record` reads one by name.

A study references a record with a :data:`RecordSpec` (``{type: file, path: ...}``,
``{type: synthetic, seed: ...}``, ``{type: chirp, ...}``, ``{type: sine, ...}`` or ``{builtin: NAME}``);
:func:`load_record` turns it into a :class:`GroundMotion`. A chirp or sine (the RTHS benchmark's
chirp input, :mod:`rths.ground_motions.analytic`) is a formula, evaluated at the run's own sample
times t_k = k / f_s instead of resampled.
"""

# the record, its readers, synthetic records and the specs a study names one by (one module each)
from .analytic import (  # noqa: F401 - re-exported
    MAX_ANALYTIC_DURATION_S,
    MAX_ANALYTIC_FREQUENCY_HZ,
    MAX_ANALYTIC_SAMPLES,
    chirp_acceleration,
    on_grid,
    sine_acceleration,
)
from .motion import SUPPORTED_FORMATS, G, GroundMotion, grid_count, resample, scale_by, scale_to_pga  # noqa: F401 - re-exported
from .readers import read_at2_record, read_csv_record, read_mat_record, read_record  # noqa: F401 - re-exported
from .specs import (  # noqa: F401 - re-exported
    ANALYTIC_RECORD_SPECS,
    BUILTIN_MANIFEST,
    BUILTIN_PACKAGE_DIR,
    BUILTIN_RECORDS,
    BUILTIN_TAG,
    RECORD_FORMS,
    BuiltinRecordSpec,
    ChirpRecordSpec,
    FileRecordSpec,
    RecordSpec,
    SineRecordSpec,
    SyntheticRecordSpec,
    builtin_catalog,
    builtin_data,
    builtin_digest,
    builtin_manifest,
    builtin_record,
    load_record,
)
from .synthetic import MAX_SYNTHETIC_SAMPLES, kanai_tajimi_envelope, synthetic_record  # noqa: F401 - re-exported
