"""Studies: the config schema, loading with located errors, references between studies, and the
expansion into runs.

    from rths.study import load_study, load_studies
"""

from .load import load_studies, load_study  # noqa: F401 - re-exported
