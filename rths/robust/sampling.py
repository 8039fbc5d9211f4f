"""The Saltelli sample of a sensitivity study (SALib's Sobol-sequence sampler, seeded): what
the config's expansion needs, kept apart from the analysis so that the schema can import it."""

import json
from functools import lru_cache

import numpy as np


def _require_salib():
    try:
        import SALib  # noqa: F401 - only whether it is installed
    except ImportError as exc:  # an optional dependency
        raise RuntimeError("a sensitivity study needs SALib: pip install 'rths[robust]'") from exc


def _problem(spec, base: dict) -> dict:
    keys = list(spec.params)
    return {"num_vars": len(keys), "names": keys,
            "bounds": [list(map(float, spec.params[k].bounds(base.get(k)))) for k in keys]}


def sample_seed(study_seed: int) -> int:
    """The SALib sampler's seed: from the study seed, apart from every other draw."""
    return int(np.random.SeedSequence([int(study_seed), 0x736F626F6C]).generate_state(1, dtype=np.uint32)[0])


@lru_cache(maxsize=8)
def _sample(problem_json: str, n: int, seed: int):
    _require_salib()
    from SALib.sample import sobol

    problem = json.loads(problem_json)
    x = sobol.sample(problem, n, calc_second_order=False, scramble=True, seed=seed)
    return tuple(tuple(float(v) for v in row) for row in x)


def saltelli_group(spec, base: dict, study_seed: int):
    """(keys, rows): the Saltelli sample of ``spec.params`` as a zip group of the sweep."""
    problem = _problem(spec, base)
    rows = _sample(json.dumps(problem, sort_keys=True), spec.samples, sample_seed(study_seed))
    return list(problem["names"]), list(rows)
