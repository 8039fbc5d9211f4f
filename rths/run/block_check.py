"""``rths validate``'s check of a study's blocks: each distinct composition of blocks its runs have
(plant, controller, sensors, substructure) that holds a user's block is set up as its first run
would be, and each of the user blocks' per-tick functions is compiled on the types that run gives
it (:func:`rths.blocks.check.check_composition`). Compositions of built-in blocks only are not
compiled (the test suite compiles every one of them)."""

def _block_ref(spec):
    """(file, class, digest) of a resolved user block spec, else None."""
    if isinstance(spec, dict) and spec.get("type") == "block" and "path" in spec:
        return ("block", spec["path"], spec.get("cls"), spec.get("sha256"))
    return None


def composition_key(params: dict):
    """What decides a run's composition of blocks, from its resolved parameters (equal keys: the
    same blocks in the same roles; a tuple of strings, booleans and None), and whether it holds a
    user's block."""
    plant = params.get("plant") or {}
    noise = plant.get("sensor_noise") or {}
    noisy = bool(noise.get("displacement_rms_m") or noise.get("force_rms_n"))  # SensorNoise.active
    ctrl = params.get("controller") or {}
    sensors = []
    for s in params.get("sensors") or ():
        sensors.append(_block_ref(s) or (s.get("type"), bool(s.get("enabled", True))) if isinstance(s, dict) else s)
    vrths = params.get("vrths")
    parts = (_block_ref(plant.get("block")) or ("model", plant.get("model")), noisy,
             _block_ref(ctrl) or ("type", ctrl.get("type")), tuple(sensors),
             None if vrths is None else ("partition" if vrths.get("partition") is not None else "frame"))
    user = any(isinstance(p, tuple) and p[0] == "block" for p in (parts[0], parts[2], *sensors))
    return parts, user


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
