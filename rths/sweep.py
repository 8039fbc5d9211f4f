"""Sweep axes: the ``sweep:`` section of a study, as groups of dotted keys and their values.

::

    sweep:
      controllers.proposed.q: [2, 3, 4, 5]            # a grid axis: a list ...
      plant.actuator.m: {start: 60, stop: 100, step: 20}   # ... or a range (stop included)
      zip:                                            # paired axes, varied together
        controllers.proposed.kp: [0.2, 0.2, 0.5]
        controllers.proposed.ki: [0.0, 0.1, 0.0]

The runs are the cartesian product of the grid axes and the zip groups (``zip`` may also be a
list of groups). Every key becomes a column of the results table.
"""

import itertools
import math


class SweepError(ValueError):
    def __init__(self, key, message):
        self.key = key
        super().__init__(message)


MAX_RANGE_VALUES = 100_000
"""A ``{start, stop, step}`` range has at most this many values."""


def _show(v) -> str:
    text = repr(v)
    return text if len(text) <= 24 else f"{text[:12]}... ({len(text)} digits)"


def _point(start, step, i):
    """start + i * step, without an overflow on the way for values near the float limit."""
    v = start + i * step
    return v if math.isfinite(v) else 2.0 * (start / 2.0 + i * (step / 2.0))


def _steps(start, stop, step) -> float:
    """(stop - start) / step, as a float that does not overflow on the way (1e308-sized ends: their
    difference is inf, the ratio is not); inf for integers beyond the floats."""
    try:
        steps = (stop - start) / step
        if not math.isfinite(steps):
            steps = stop / step - start / step
        return steps
    except OverflowError:
        return math.inf


def expand_values(key, spec):
    """A list of values, or ``{start, stop, step}`` (stop included when on the grid)."""
    if isinstance(spec, list):
        if not spec:
            raise SweepError(key, "expected a non-empty list of values")
        return spec
    if isinstance(spec, dict) and set(spec) == {"start", "stop", "step"}:
        start, stop, step = spec["start"], spec["stop"], spec["step"]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (start, stop, step)):
            raise SweepError(key, f"expected numbers for start, stop, step, found {spec}")
        if any(isinstance(v, float) and not math.isfinite(v) for v in (start, stop, step)):
            raise SweepError(key, f"expected finite numbers for start, stop, step, found {spec}")
        steps = _steps(start, stop, step) if step != 0 else math.nan
        if step == 0 or steps < 0:
            raise SweepError(key, f"a step of {step} never goes from {start} to {stop}")
        if not steps < MAX_RANGE_VALUES:  # inf and nan too: before the count becomes an integer
            raise SweepError(key, f"the range from {_show(start)} to {_show(stop)} in steps of {_show(step)} "
                                  f"has more than {MAX_RANGE_VALUES} values; expected at most {MAX_RANGE_VALUES}")
        n = int(math.floor(steps + 1e-9)) + 1
        if n > MAX_RANGE_VALUES:
            raise SweepError(key, f"the range has {n} values; expected at most {MAX_RANGE_VALUES}")
        ints = all(isinstance(v, int) for v in (start, stop, step))
        # start + i * step, not accumulated: no drift; rounded to 12 digits to drop round-off
        return [start + i * step if ints else round(_point(start, step, i), 12) for i in range(n)]
    raise SweepError(key, f"expected a list of values or {{start, stop, step}}, found {spec!r}")


def sweep_groups(sweep: dict):
    """[(keys, rows)] with rows a list of value tuples; raises SweepError naming the key."""
    if not isinstance(sweep, dict):
        raise SweepError("sweep", f"expected a mapping of dotted keys to values, found {type(sweep).__name__}")
    groups = []
    for key, spec in sweep.items():
        if key != "zip":
            groups.append(([key], [(v,) for v in expand_values(key, spec)]))
            continue
        zips = spec if isinstance(spec, list) else [spec]
        for z in zips:
            if not isinstance(z, dict) or not z:
                raise SweepError("zip", "expected a mapping of dotted keys to equally long value lists")
            keys = list(z)
            columns = [expand_values(f"zip.{k}", z[k]) for k in keys]
            lengths = {k: len(c) for k, c in zip(keys, columns)}
            if len(set(lengths.values())) != 1:
                raise SweepError("zip", f"expected equally long lists, found lengths {lengths}")
            groups.append((keys, list(zip(*columns))))
    return groups


def group_points(groups):
    """Every point of the cartesian product of ``groups`` as (key, value) pairs, in a stable order."""
    for combo in itertools.product(*[rows for _, rows in groups]):
        yield [(k, v) for (keys, _), row in zip(groups, combo) for k, v in zip(keys, row)]


def sweep_points(sweep: dict):
    """Every point of a ``sweep:`` section."""
    return group_points(sweep_groups(sweep))


# --------------------------------------------------------------------------------------------
# seeded random perturbation

SEED_KEY = "seed"
TRIAL_KEY = "trial"  # with perturb.include_nominal: 0 the nominal trial, 1..samples the draws
NOT_CONFIG_KEYS = (SEED_KEY, TRIAL_KEY)  # perturbation columns that are not config keys


def run_seeds(study_seed: int, samples: int):
    """One seed per sample, derived from the study seed (numpy SeedSequence.spawn)."""
    import numpy as np

    return [int(child.generate_state(1, dtype=np.uint32)[0])
            for child in np.random.SeedSequence(int(study_seed)).spawn(samples)]


def perturbation_group(perturb, base_values: dict, study_seed: int):
    """(keys, rows): ``perturb.samples`` draws of every perturbed key, plus each draw's seed.

    ``base_values`` maps each key to its configured value (the centre of a relative spread).
    """
    import numpy as np

    keys = list(perturb.params)
    rows = []
    for seed in run_seeds(study_seed, perturb.samples):
        rng = np.random.default_rng(seed)
        row = [float(perturb.params[k].draw(rng, base_values[k])) for k in keys]
        rows.append((*row, seed))
    if not getattr(perturb, "include_nominal", False):
        return [*keys, SEED_KEY], rows
    # trial 0: the configured values, with a seed of its own (its sensor noise); the draws keep theirs
    nominal = (*[float(base_values[k]) for k in keys], nominal_seed(study_seed))
    return [*keys, SEED_KEY, TRIAL_KEY], [(*row, i) for i, row in enumerate([nominal, *rows])]


def nominal_seed(study_seed: int) -> int:
    """The seed of the nominal trial (``perturb.include_nominal``): from the study seed, apart from
    the draws' ``SeedSequence.spawn`` children."""
    import numpy as np

    return int(np.random.SeedSequence([int(study_seed), 0x6E6F6D]).generate_state(1, dtype=np.uint32)[0])
