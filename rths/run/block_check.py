"""``rths validate``'s check of a study's blocks: each distinct composition of blocks its runs have
(plant, controller, sensors, substructure) that holds a user's block is set up as its first run
would be, and each of the user blocks' per-tick functions is compiled on the types that run gives
it (:func:`rths.blocks.check.check_composition`). Compositions of built-in blocks only are not
compiled (the test suite compiles every one of them)."""

import functools


def composition_key(params: dict):
    """The blocks of a run's composition (:meth:`rths.blocks.compose.Composition.key`: equal keys,
    the same blocks in the same roles), from its resolved parameters by the composer the run
    itself uses (:func:`rths.simulate.compose`), and whether one of them is a user's block."""
    import json

    parts = {name: params.get(name) for name in ("plant", "controller", "sensors")}
    parts["partitioned"] = None if params.get("vrths") is None else params["vrths"].get("partition") is not None
    return _composition_key(json.dumps(parts, sort_keys=True))


@functools.lru_cache(maxsize=256)
def _composition_key(parts_json: str):
    # a study's runs share a few compositions: each is composed once
    import json

    from ..controllers import ControllerSpec
    from ..plant import PlantParams
    from ..sensors import SensorSpec
    from ..simulate import compose
    from ..vrths import substructure_block
    from .execute import _adapter

    parts = json.loads(parts_json)
    try:
        plant = PlantParams.model_validate(parts["plant"] or {})
        controller = _adapter(ControllerSpec).validate_python(parts["controller"])
        sensors = [_adapter(SensorSpec).validate_python(s) for s in parts["sensors"] or ()]
        partitioned = parts["partitioned"]
        sub = None if partitioned is None else (substructure_block(partitioned), None)
        comp, _ = compose(controller, plant, sensors, sub)
    except Exception:  # noqa: BLE001 - a run that cannot be composed (an earlier study's placeholder):
        return ("not composed", parts_json), True  # checked as its own composition, where its error shows
    user = any(not block.__module__.startswith("rths.") for _, block in comp.roles())
    return comp.key(), user


def check_study_blocks(study) -> list:
    """The problems of ``study``'s user blocks (``FILE:LINE: Class.function ...``, each once, with
    the runs it concerns), from the first run of each composition that holds one; [] when there is
    none, or in a process that runs the kernels as plain Python (``RTHS_JIT=0``: nothing to type)."""
    from pathlib import Path

    if study.kind == "identify":
        return []
    firsts = {}
    for run in study.runs:
        key, user = composition_key(run["params"])
        if user and key not in firsts:
            firsts[key] = run
    from ..blocks.kernels import interpreted  # (hashes rths.blocks' sources: not for built-in blocks only)

    if not firsts or interpreted():
        return []
    from ..blocks.check import check_composition
    from ..blocks.run import BlockRunError, _roles, _setup
    from .execute import prepare_run

    problems: dict[str, list[str]] = {}  # message -> the runs it was found in
    for run in firsts.values():
        which = f"run {run['run_id']} ({run['signal']}, {run['controller']})"
        try:
            pr = prepare_run(run, Path(study.base_dir), {})
            states = [_setup(role, block, p, pr.ctx) for role, block, p in _roles(pr.comp, pr.params)]
        except BlockRunError as exc:  # a user block's set-up raised
            problems.setdefault(str(exc), []).append(which)
            continue
        except Exception as exc:  # noqa: BLE001 - the run cannot even be made ready: it would be an error row
            if not study.deferred:  # (placeholders for an earlier study's results may not run)
                problems.setdefault(f"{type(exc).__name__}: {exc}", []).append(which)
            continue
        for message in check_composition(pr.comp, states, pr.d):
            problems.setdefault(message, []).append(f"{which}: {pr.comp.describe()}")
    return [f"{message} [{study.name}: {whom[0]}"
            + (f" and {len(whom) - 1} other compositions" if len(whom) > 1 else "")
            + "]" for message, whom in problems.items()]
