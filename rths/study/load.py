"""Loading a config file: read, merge defaults, apply overrides, resolve references and
blocks, validate, expand. Every problem of a file is reported at once as
``FILE:LINE: dotted.path: message`` (:class:`rths.errors.ConfigError`)."""

import copy
import traceback
from collections.abc import Sequence
from pathlib import Path

from pydantic import ValidationError

from ..errors import ConfigError, RthsError
from .checks import _check_signal_files, _check_sweep_targets
from .locations import (
    INTERNAL_ERROR,
    _issue_order,
    _line_of,
    _validation_issues,
    _where,
    catch_all_enabled,
    did_you_mean,
)
from .raw import _deep_merge, _fill_controller_types, _set_override
from .refs import _RefContext, _resolve_identified
from .schema import Study
from .select import apply_cut, parse_items, select_entries, study_reads
from .user_blocks import _resolve_blocks
from .yamlio import decode_config, load_with_lines


def _read_file(path):
    """``([(raw study, lines)], multi)`` of a config file: one study, or (multi) ``studies:`` with
    ``defaults:``."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ConfigError([(source, "config file not found" if not path.exists()
                            else "expected a YAML file, found a folder")])
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError([(source, f"cannot read the config ({exc.strerror or exc})")]) from None
    raw, lines = load_with_lines(decode_config(data, source), source)
    if not isinstance(raw, dict):
        raise ConfigError([(f"{source}:1", "expected a mapping of study settings at the top level")])
    if "studies" not in raw:
        return [(raw, lines)], False
    extra = set(raw) - {"studies", "defaults", "description"}
    studies, defaults = raw["studies"], raw.get("defaults") or {}
    if extra or not isinstance(studies, list) or not studies or not isinstance(defaults, dict):
        unknown = "".join(f"; unknown key {k!r}{did_you_mean(k, ('studies', 'defaults', 'description'))}"
                          for k in sorted(map(str, extra)))
        raise ConfigError([(f"{source}:1", "a multi-study file holds `studies:` (a list of studies) and an "
                                           "optional `defaults:` mapping" + unknown)])
    out = []
    for i, st in enumerate(studies):
        if not isinstance(st, dict):
            raise ConfigError([(f"{source}:{_line_of(lines, ('studies', i))}: studies.{i}",
                                "expected a study mapping")])
        # line numbers: the study's own keys, then the defaults it inherits
        sub = {p[1:]: ln for p, ln in lines.items() if p[:1] == ("defaults",)}
        sub.update({p[2:]: ln for p, ln in lines.items() if p[:2] == ("studies", i) and len(p) > 2})
        out.append((_deep_merge(defaults, st), sub))
    return out, True


def load_study(path, overrides: Sequence[str] = (), out_dir=None) -> Study:
    """Read, validate and expand a one-study config. Raises :class:`ConfigError` listing every issue."""
    studies = load_studies(path, overrides, out_dir)
    if len(studies) != 1:
        raise ConfigError([(str(path), f"expected one study, found {len(studies)} (use load_studies)")])
    return studies[0]


def _internal_error(exc) -> str:
    """The catch-all's message: what was raised and where in rths (for the report)."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f"{Path(__file__).parents[1]}" in f.filename]
    site = f" at {Path(frames[-1].filename).name}:{frames[-1].lineno}" if frames else ""
    return f"{INTERNAL_ERROR} ({type(exc).__name__}{site}: {exc}); please report it"


def load_studies(path, overrides: Sequence[str] = (), out_dir=None, only=None, studies=None, cuts=(),
                 notes=None, verb="running") -> list:
    """Every study of a config file, validated and expanded.

    ``study:NAME`` references (``{from: study:NAME}``) name the results of an earlier study of
    the same file under ``out_dir``; while those do not exist yet, placeholders stand in and
    the study is marked ``deferred`` (load it again, with ``only``, its ``index`` in the file,
    once the earlier ones ran).

    ``studies`` (names, ``--study``): only those studies and the earlier ones they read from,
    each of these said in ``notes`` (a list, when given: "B reads A: {verb} it too"). ``cuts``
    (``--only KEY=NAME,...``) keep only the named entries of a mapping, after every override.
    In a file with ``studies:``, an override or cut whose key begins with a study's name
    applies to that study only (:mod:`rths.study.select`, which has the rule for ambiguous keys).

    An internal error (a bug of rths, not a problem of the file) is reported as the issue
    ``rths could not check this config (...); please report it``, unless the catch-all is off
    (``RTHS_NO_CATCH_ALL=1``, :func:`rths.study.locations.catch_all_enabled`): then it propagates.
    """
    try:
        return _load_studies(path, overrides, out_dir, only, studies, cuts, notes, verb)
    except (ConfigError, RthsError):
        raise
    except Exception as exc:
        if not catch_all_enabled():
            raise
        raise ConfigError([(str(path), _internal_error(exc))]) from None


def _load_studies(path, overrides, out_dir, only, studies, cuts, notes, verb):
    path = Path(path)
    source = str(path)
    try:
        entries, multi = _read_file(path)
    except RecursionError:
        raise ConfigError([(source, "nesting too deep; expected a config")]) from None
    names = [raw.get("study") for raw, _ in entries]
    # a name that is not text (a list, a mapping) names no study: the schema reports it in its study
    names = [n if isinstance(n, str) else None for n in names]
    sets, kept, line_issues = parse_items(overrides, cuts, names, multi)  # the command line's, reported last
    for i, (raw, lines) in enumerate(entries):  # every override first, then every cut; then what reads what
        for item in sets:
            if item.scope is None or item.scope == names[i]:
                line_issues += _set_override(raw, lines, item.key, item.value, names[i] if multi else None, source)
    cut_found, cut_issues, cut_notes = set(), [[] for _ in entries], [[] for _ in entries]
    for i, (raw, _) in enumerate(entries):
        label = f"study {names[i]}: " if multi else ""
        for n, cut in enumerate(kept):
            if cut.scope is None or cut.scope == names[i]:
                found, found_issues = apply_cut(raw, cut, label, cut_notes[i])
                cut_issues[i] += found_issues
                if found:
                    cut_found.add((n, i))
    chosen = set(range(len(entries)))
    if studies:
        chosen, said = select_entries(names, [study_reads(raw) for raw, _ in entries], list(studies), source, verb)
        if notes is not None:
            notes += said
        for item in sets + kept:
            if item.scope is not None and names.index(item.scope) not in chosen:
                line_issues.append((item.where, f"study {item.scope!r} is not selected (--study {', '.join(studies)}); "
                                                f"add --study {item.scope} or drop this {item.flag}"))
    for n, cut in enumerate(kept):
        if not any((n, i) in cut_found for i in chosen if cut.scope in (None, names[i])):
            if cut.scope is not None:
                if names.index(cut.scope) in chosen:
                    line_issues.append((cut.where, f"study {cut.scope!r} has no {cut.key}"))
            else:
                line_issues.append((cut.where, f"no {'selected ' if studies else ''}study has {cut.key}" if multi
                                    else f"the study has no {cut.key}"))
    if notes is not None:
        notes += [note for i in sorted(chosen) for note in cut_notes[i]]
    loaded, issues = [], []
    for i, (raw, lines) in enumerate(entries):
        if i not in chosen or (only is not None and i != only):
            continue
        try:
            study = _load_one(raw, lines, source, path.parent, out_dir, names[:i], entries, cut_issues[i])
            study.index = i  # its place in the file (``only``)
            loaded.append(study)
        except ConfigError as exc:
            issues += exc.issues
        except RthsError as exc:  # rths's own error about a file the study reads: it names that file
            issues.append((source, str(exc)))
        except Exception as exc:
            if not catch_all_enabled():
                raise
            issues.append((source + (f" (study {names[i]})" if multi and names[i] else ""), _internal_error(exc)))
    dup = {n for n in names if n is not None and names.count(n) > 1}
    if dup:
        issues.append((source, f"study names must be unique in a file, found {sorted(dup)} more than once"))
    issues += line_issues
    if issues:
        raise ConfigError(list(dict.fromkeys(issues)))
    return loaded


def _load_one(raw, lines, source, base_dir, out_dir, earlier, entries, issues=()):
    issues = list(issues)  # found before: the command line's cuts of this study
    from .kinds import KINDS

    kind = raw.get("kind", "tracking")
    if not isinstance(kind, str) or kind not in KINDS:
        where = _where(source, _line_of(lines, ("kind",)))
        raise ConfigError(issues + [(f"{where}: kind", f"expected one of {', '.join(KINDS)}, found {kind!r}")])
    refs = _RefContext(out_dir, earlier, entries)
    checked = raw
    study_kind = KINDS[kind]
    if study_kind.runs_study:
        _fill_controller_types(raw)
        issues += _check_sweep_targets(raw, lines, source)
        issues += _check_signal_files(raw, lines, source, base_dir)
        issues += _resolve_identified(raw, lines, source, base_dir, refs)
        checked = copy.deepcopy(raw)
        issues += _resolve_blocks(checked, lines, source, base_dir)
    try:
        config = study_kind.Config.model_validate(checked)
    except ValidationError as exc:
        issues += _validation_issues(exc, checked, lines, source, model=study_kind.Config)
    if not issues:
        issues += study_kind.check(config, lines, source)
    if issues:
        raise ConfigError(sorted(issues, key=_issue_order))
    runs = study_kind.expand(config, raw, lines, source, base_dir, refs)
    study = Study(config, raw, source, base_dir, runs)
    study.deferred = refs.deferred
    study.lines = lines
    return study
