"""Expansion of a validated study into its runs: one per configured (sweep point, case,
controller), each with its identity (names and sweep point, hashed into ``run_id``) and its
full resolved parameters (what the numbers depend on)."""

import copy
import hashlib
import json
from pathlib import Path

from pydantic import ValidationError

from ..errors import ConfigError
from ..results.store import run_id_of, run_identity
from ..signals import CsvSignal, ReferenceResponseSignal, read_displacement_csv, resolve
from ..sweep import NOT_CONFIG_KEYS, SEED_KEY, group_points
from .locations import _line_of, _validation_issues, _where
from .raw import DottedKeyError, _fill_controller_types, path_of, set_dotted
from .refs import _resolve_identified
from .schema import StudyConfig
from .user_blocks import _resolve_blocks

MAX_RUNS = 1_000_000


"""A study expands to at most this many runs (checked before the sweep is expanded)."""


MAX_TICKS = 20_000_000


"""A run has at most this many controller ticks (about 2.5 GB of histories at q = 4)."""


def _file_digest(path: Path, cache: dict):
    if path not in cache:
        cache[path] = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    return cache[path]


def _axis_applies(key: str, signal: str, controller: str) -> bool:
    parts = key.split(".")
    if parts[0] == "signals":
        return parts[1] == signal
    if parts[:2] == ["vrths", "records"]:
        return signal.split("@")[0] == parts[2]
    if parts[0] == "controllers":
        return parts[1] == controller
    return True


def _with_digest(record: dict, base_dir: Path, digests: dict) -> dict:
    # a record file's content is part of the run's identity
    if record.get("type") == "file":
        path = resolve(record["path"], base_dir)
        if path.is_file():
            record = dict(record, sha256=_file_digest(path, digests))
    return record


def _record_duration(rec, base_dir: Path, cache: dict) -> float:
    from ..ground_motions import ANALYTIC_RECORD_SPECS, load_record

    if isinstance(rec, ANALYTIC_RECORD_SPECS):
        return float(rec.duration_s)  # a formula, sampled at the run's f_s: its length needs no samples
    key = json.dumps(rec.model_dump(mode="json"), sort_keys=True)
    if key not in cache:
        cache[key] = float(load_record(rec, base_dir).duration_s)
    return cache[key]


def _cases(cfg, base_dir: Path, digests: dict, durations: dict):
    """What each controller is run on: (name, parameters, extra row columns, duration [s],
    config path) per case."""
    for name, sig in cfg.signals.items():
        p = sig.model_dump(mode="json")
        if isinstance(sig, CsvSignal):
            p["sha256"] = _file_digest(resolve(sig.path, base_dir), digests)
            t, _ = read_displacement_csv(resolve(sig.path, base_dir))
            span = float(t[-1] - t[0])
            duration = span if sig.duration_s is None else min(sig.duration_s, span)
        elif isinstance(sig, ReferenceResponseSignal):
            p["record"] = _with_digest(p["record"], base_dir, digests)
            duration = (sig.duration_s if sig.duration_s is not None
                        else _record_duration(sig.record, base_dir, durations)) + sig.pad_s
        else:
            duration = sig.duration_s
        yield name, {"signal": p}, {}, duration, ("signals", name)
    v = cfg.vrths
    if v is None:
        return
    for name, rec in v.records.items():
        duration = (v.duration_s if v.duration_s is not None else _record_duration(rec, base_dir, durations)) + v.pad_s
        for value in v.scaling.values:
            exp = {
                "record_name": name, "record": _with_digest(rec.model_dump(mode="json"), base_dir, digests),
                v.scaling.mode: value, "pad_s": v.pad_s, "duration_s": v.duration_s,
                "structure": v.structure.model_dump(mode="json", exclude_none=True),
                "integrator": v.integrator, "bound_m": v.bound_m,
                **({"partition": v.partition.model_dump(mode="json"), "protocol": v.protocol or "published"}
                   if v.partition is not None else {}),
            }
            cols = {"record": name, "pga_g": value if v.scaling.mode == "pga_g" else None}
            if v.structure.benchmark_case is not None:  # the benchmark's building case, as its tables number it
                cols["benchmark_case"] = v.structure.benchmark_case
            if v.partition is not None:  # which protocol the benchmark's numbers came from
                cols["protocol"] = v.protocol or "published"
            yield (f"{name}@{value:g}" + ("g" if v.scaling.mode == "pga_g" else "x"), {"vrths": exp}, cols, duration,
                   ("vrths", "records", name))


def noise_seed(study_seed: int, sample_seed=None, stream=None) -> int:
    """The sensor-noise seed of a run that gives none: from the study seed and, in a perturbed
    study, the run's sample seed. Every controller and sweep point of a sample sees the same
    noise (paired comparisons); every sample sees its own. ``stream`` (a sensor's place in
    ``sensors:``, from 1) gives that sensor a noise of its own, apart from ``plant.sensor_noise``."""
    import numpy as np

    entropy = [int(study_seed), 0x6E6F697365] + ([] if sample_seed is None else [int(sample_seed)])
    if stream is not None:
        entropy += [0x73656E73, int(stream)]
    return int(np.random.SeedSequence(entropy).generate_state(1, dtype=np.uint32)[0])


def _run_count_issues(config, lines, source):
    """The run count from the sweep's sizes, before anything is expanded."""
    import math

    points = math.prod(len(rows) for _, rows in config.groups())
    cases = len(config.signals) + (len(config.vrths.records) * len(config.vrths.scaling.values)
                                   if config.vrths is not None else 0)
    n = points * cases * len(config.controllers)
    if n > MAX_RUNS:
        where = _where(source, _line_of(lines, ("sweep",)) or _line_of(lines, ("perturb",)))
        return [(f"{where}: sweep", f"the study expands to {n} runs ({points} sweep points x {cases} cases x "
                                    f"{len(config.controllers)} controllers); expected at most {MAX_RUNS}")]
    return []


def _case_issues(cfg, case_name, duration, path, lines, source):
    """A run's length and its evaluation window, checked against the case's duration."""
    import math

    issues = []
    n = duration * cfg.sample_rate_hz
    if not math.isfinite(n):  # 1e308 s, or a duration times 1e308 Hz: more ticks than a float holds
        issues.append((f"{_where(source, _line_of(lines, path))}: {'.'.join(path)}",
                       f"{duration:g} s at {cfg.sample_rate_hz:g} Hz is more ticks than a number can hold; expected "
                       f"at most {MAX_TICKS} ticks per run (shorten duration_s or lower sample_rate_hz)"))
        return issues  # and nothing else about this case: its window is measured in those ticks
    if n > MAX_TICKS:
        issues.append((f"{_where(source, _line_of(lines, path))}: {'.'.join(path)}",
                       f"{duration:g} s at {cfg.sample_rate_hz:g} Hz is {n:.3g} ticks per run; expected at most "
                       f"{MAX_TICKS} (shorten duration_s or lower sample_rate_hz)"))
    elif n < 2:
        issues.append((f"{_where(source, _line_of(lines, path))}: {'.'.join(path)}",
                       f"{duration:g} s at {cfg.sample_rate_hz:g} Hz is fewer than 2 ticks"))
    w = cfg.indicators.window
    wpath = ("indicators", "window")
    where = f"{_where(source, _line_of(lines, wpath))}: indicators.window"
    tick = 1.0 / cfg.sample_rate_hz
    if w.start_s >= duration:
        issues.append((where, f"starts at {w.start_s:g} s, after the end of {case_name!r} ({duration:g} s)"))
    elif w.end_s is not None and w.end_s > duration + tick:
        issues.append((where, f"ends at {w.end_s:g} s, beyond the end of {case_name!r} ({duration:g} s); "
                              f"expected end_s <= {duration:g} or null (the end)"))
    elif round((min(duration, w.end_s if w.end_s is not None else duration) - w.start_s) * cfg.sample_rate_hz) < 2:
        issues.append((where, f"holds fewer than 2 samples of {case_name!r}"))
    return issues


def _axis_line(lines, key):
    """The line of a sweep, zip or perturbation key (``key`` as the file writes it)."""
    for path in lines:
        if path and path[-1] == key and (path[:1] == ("sweep",) or path[:2] == ("perturb", "params")
                                         or path[:2] == ("sensitivity", "params")):
            return lines[path]
    return _line_of(lines, ("sweep",)) or _line_of(lines, ("perturb",)) or _line_of(lines, ("sensitivity",))


def expand_runs(config: StudyConfig, raw: dict, lines: dict, source: str, base_dir: Path, refs=None):
    """Every (sweep point, case, controller) as a run dict, one per configured run.

    A run is ``{run_id, identity, study, signal, controller, axes, params, columns,
    save_history}``: ``identity`` (names and sweep point) gives ``run_id``; ``params`` (the full
    resolved parameters, defaults included) is what the numbers depend on. A sweep axis that
    does not apply to a run (another controller's gain) leaves its sweep point unchanged, so
    that run appears once.
    """
    issues = _run_count_issues(config, lines, source)
    if issues:
        raise ConfigError(issues)
    axes = config.axes
    groups = config.groups()
    runs, seen = [], set()
    digests: dict[Path, str] = {}  # a file's sha256, each file read once
    durations: dict[str, float] = {}  # a record's length [s], each record loaded once
    for pairs in group_points(groups):
        point = [v for _, v in pairs]
        if axes:
            raw_c = copy.deepcopy(raw)
            label = ", ".join(f"{k}={v!r}" for k, v in zip(axes, point))
            # a swept value's problems are at its sweep (or perturbation) key's line
            point_lines, bad = dict(lines), []
            for key, value in pairs:
                if key not in NOT_CONFIG_KEYS:
                    try:
                        set_dotted(raw_c, key, value)
                    except DottedKeyError as exc:
                        bad.append((f"[sweep {label}] {_where(source, _axis_line(lines, key))}: sweep.{key}", str(exc)))
                        continue
                    target = path_of(raw_c, key)
                    for p in [p for p in point_lines if p[:len(target)] == target]:
                        del point_lines[p]
                    point_lines[target] = _axis_line(lines, key)
            if bad:
                issues += bad
                continue
            _fill_controller_types(raw_c)
            ref_issues = _resolve_identified(raw_c, point_lines, source, base_dir, refs)
            ref_issues += _resolve_blocks(raw_c, point_lines, source, base_dir)
            if ref_issues:
                issues += ref_issues
                continue
            try:
                cfg = StudyConfig.model_validate(raw_c)
            except ValidationError as exc:
                issues += _validation_issues(exc, raw_c, point_lines, source, prefix=f"[sweep {label}] ",
                                             model=StudyConfig)
                continue
        else:
            cfg = config
        sample_seed = dict(pairs).get(SEED_KEY) if config.perturb is not None else None
        plant = cfg.plant.model_dump(mode="json")
        if cfg.plant.sensor_noise.active and cfg.plant.sensor_noise.seed is None:
            plant["sensor_noise"]["seed"] = noise_seed(cfg.seed, sample_seed)
        sensors = [x.model_dump(mode="json") for x in cfg.sensors]
        for i, x in enumerate(sensors):
            if x.get("type") == "band_limited_noise" and x.get("seed") is None:
                x["seed"] = noise_seed(cfg.seed, sample_seed, stream=i + 1)
        for case_name, case_params, case_cols, duration, case_path in _cases(cfg, base_dir, digests, durations):
            found = _case_issues(cfg, case_name, duration, case_path, lines, source)
            if found:  # a case that cannot run has no runs (their lengths are what is wrong)
                issues += found
                continue
            for ctrl_name, ctrl in cfg.controllers.items():
                axis_values = {
                    k: (v if _axis_applies(k, case_name, ctrl_name) else None) for k, v in zip(axes, point)
                }
                identity = run_identity(cfg.study, case_name, ctrl_name,
                                        {k: v for k, v in axis_values.items() if v is not None})
                rid = run_id_of(identity)
                if rid in seen:
                    continue  # a sweep axis of another controller or case: the same configured run
                seen.add(rid)
                params = {
                    **({"seed": sample_seed} if sample_seed is not None else {}),
                    "sample_rate_hz": cfg.sample_rate_hz,
                    "substeps": cfg.substeps,
                    "plant": plant,
                    "indicators": cfg.indicators.model_dump(mode="json"),
                    **case_params,
                    "controller": ctrl.model_dump(mode="json"),
                    **({"sensors": sensors} if cfg.sensors else {}),
                }
                keep = cfg.save_histories
                runs.append({
                    "run_id": rid, "identity": identity, "study": cfg.study, "signal": case_name,
                    "controller": ctrl_name, "axes": axis_values, "params": params, "columns": case_cols,
                    "ticks": int(round(duration * cfg.sample_rate_hz)),  # the run's length (not its identity)
                    "save_history": keep if isinstance(keep, bool)
                    else (case_name in keep or case_name.split("@")[0] in keep),
                })
    if issues:
        # the same problem at many sweep points is reported once
        raise ConfigError(list(dict.fromkeys(issues)))
    return runs
