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
from .motion import (G, SUPPORTED_FORMATS, GroundMotion, scale_by, scale_to_pga, grid_count, resample)  # noqa: F401
from .readers import (read_record, read_csv_record, read_mat_record, read_at2_record)  # noqa: F401
from .synthetic import (kanai_tajimi_envelope, MAX_SYNTHETIC_SAMPLES, synthetic_record)  # noqa: F401
from .analytic import (MAX_ANALYTIC_DURATION_S, MAX_ANALYTIC_FREQUENCY_HZ, MAX_ANALYTIC_SAMPLES, chirp_acceleration, sine_acceleration, on_grid)  # noqa: F401
from .specs import (FileRecordSpec, SyntheticRecordSpec, ChirpRecordSpec, SineRecordSpec, ANALYTIC_RECORD_SPECS, BUILTIN_PACKAGE_DIR, BUILTIN_MANIFEST, builtin_catalog, builtin_manifest, BUILTIN_RECORDS, builtin_data, builtin_digest, builtin_record, BuiltinRecordSpec, BUILTIN_TAG, RECORD_FORMS, RecordSpec, load_record)  # noqa: F401
