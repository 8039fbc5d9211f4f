"""Choosing and cutting the studies of a config file from the command line.

* ``--study NAME`` (:func:`select_entries`): only these studies of a file, and every earlier
  study one of them reads from (``{from: "study:NAME"}``), which is loaded (and run) too.
* ``--set NAME.dotted.key=value`` (:func:`scope_key`): in a file with ``studies:``, a key whose
  first part is the name of a study of the file applies to that study only; any other key to
  every study, as in a one-study file.
* ``--only KEY=NAME[,NAME...]`` (:func:`apply_cut`): keep only the named entries of a mapping
  (``controllers``, ``vrths.records``, ``signals``, ...); KEY is scoped as ``--set``'s.

Ambiguous keys: ``studies.NAME.key`` always means study NAME's key and ``studies.*.key``
every study's. A short key whose first part is both a study's name and a config key
(a study named ``plant``: ``plant.actuator.m``), or that two study names begin (``a`` and
``a.b``: ``a.b.seed``), is an error naming those explicit spellings, never a guess.
"""

from dataclasses import dataclass

from ..errors import ConfigError
from .locations import did_you_mean
from .raw import DOTTED_KEY
from .refs import STUDY_PREFIX
from .yamlio import parse_scalar

EXPLICIT = "studies"  # studies.NAME.key: that study; studies.*.key: every study
EVERY = "*"


def config_keys():
    """The top-level keys of a study (every kind's)."""
    from .kinds import KINDS

    return {f for kind in KINDS.values() for f in kind.Config.model_fields}


@dataclass(frozen=True)
class Override:
    """One ``--set`` or ``--only`` item: the study it applies to (None: every study), the key
    inside the study and the value (parsed YAML for ``--set``, a tuple of names for ``--only``)."""

    flag: str
    item: str
    scope: object
    key: str
    value: object

    @property
    def where(self):
        return f"{self.flag} {self.item[:80]!r}"


def _narrow(hits, key):
    """Of study names that begin ``key`` (``a`` and ``a.b`` begin ``a.b.seed``), those after which
    a config key follows (``a.b``), when there are any."""
    if len(hits) < 2:
        return hits
    keyed = [n for n in hits if key[len(n) + 1:].split(".")[0] in config_keys()]
    return keyed or hits


def scope_key(key, names, multi):
    """``(study name or None, key inside the study)``; ValueError when the key is ambiguous or
    ``studies.NAME`` names no study. Only a file with ``studies:`` (``multi``) has scopes."""
    if not multi:
        return None, key
    names = [n for n in names if isinstance(n, str)]
    listed = ", ".join(names)
    if key.startswith(EXPLICIT + "."):
        rest = key[len(EXPLICIT) + 1:]
        if rest.startswith(EVERY + "."):
            return None, rest[len(EVERY) + 1:]
        hits = _narrow([n for n in names if rest.startswith(n + ".")], rest)
        if len(hits) == 1:
            return hits[0], rest[len(hits[0]) + 1:]
        if not hits:
            first = rest.split(".")[0]
            raise ValueError(f"expected {EXPLICIT}.NAME.key with NAME a study of this file (has: {listed}) or "
                             f"{EVERY}, found {first!r}{did_you_mean(first, names)}")
        raise ValueError(f"the studies {', '.join(map(repr, hits))} all begin {rest!r}; ambiguous (rename a study)")
    hits = _narrow([n for n in names if key.startswith(n + ".")], key)
    if not hits:
        return None, key
    if len(hits) > 1:  # studies.NAME.key has the same ambiguity
        raise ValueError(f"ambiguous: the studies {', '.join(map(repr, hits))} all begin the key; rename a study")
    first = key.split(".")[0]
    if first in config_keys():
        raise ValueError(f"ambiguous: {first!r} is both a study of this file and a config key; write "
                         f"{EXPLICIT}.{hits[0]}.{key[len(hits[0]) + 1:]} (study {hits[0]!r} only) or "
                         f"{EXPLICIT}.{EVERY}.{key} (every study)")
    return hits[0], key[len(hits[0]) + 1:]


def parse_items(overrides, cuts, names, multi):
    """``(sets, cuts, issues)``: the ``--set`` and ``--only`` items read and scoped; every bad
    item is an issue naming it (the same checks as before scopes, plus the scope's)."""
    sets, kept, issues = [], [], []
    for flag, items, out in (("--set", overrides, sets), ("--only", cuts, kept)):
        shape = "dotted.key=value" if flag == "--set" else "KEY=NAME[,NAME...]"
        for item in items or ():
            where = f"{flag} {item[:80]!r}"
            if "=" not in item:
                issues.append((where, f"expected {shape}"))
                continue
            typed, value = (part.strip() for part in item.split("=", 1))
            try:
                scope, key = scope_key(typed, names, multi)
            except ValueError as exc:
                issues.append((where, str(exc)))
                continue
            if not DOTTED_KEY.match(key) or any(not p for p in key.split(".")):
                example = "controllers.proposed.kp" if flag == "--set" else "vrths.records"
                issues.append((where, f"expected a dotted key of names (e.g. {example}), found {key!r}"))
                continue
            if flag == "--set":
                try:
                    parsed = parse_scalar(value, f"--set {typed}")
                except ConfigError as exc:
                    issues += exc.issues
                    continue
            else:
                parsed = tuple(n.strip() for n in value.split(","))
                if not value.strip() or any(not n for n in parsed):
                    issues.append((where, f"expected {shape}: the names of the entries to keep, found {value!r}"))
                    continue
            out.append(Override(flag, item, scope, key, parsed))
    return sets, kept, issues


def study_reads(raw):
    """The studies a raw study reads from (``{from: "study:NAME"}`` in its controllers), in order."""
    out = []
    ctrls = raw.get("controllers") if isinstance(raw, dict) else None
    for spec in (ctrls.values() if isinstance(ctrls, dict) else []):
        for ref in (spec.values() if isinstance(spec, dict) else []):
            src = ref.get("from") if isinstance(ref, dict) else None
            if isinstance(src, str) and src.startswith(STUDY_PREFIX) and src[len(STUDY_PREFIX):] not in out:
                out.append(src[len(STUDY_PREFIX):])
    return out


def select_entries(names, reads, wanted, source, verb="running"):
    """``(indices, notes)``: the entries of the studies named in ``wanted`` and of every earlier
    study they read from, directly or not; a note for each of those. An unknown name is a
    :class:`ConfigError` listing the file's studies."""
    issues = []
    for w in wanted:
        if w not in names:
            listed = ", ".join(n for n in names if isinstance(n, str)) or "no named study"
            issues.append((f"--study {w[:80]!r}", f"no study named {w!r} in {source} (has: {listed})"
                                                  f"{did_you_mean(w, names)}"))
    if issues:
        raise ConfigError(issues)
    chosen = {i for i, n in enumerate(names) if n in wanted}
    for i in range(len(names) - 1, -1, -1):  # a study reads earlier ones only: one pass backwards
        if i in chosen:
            chosen.update(j for j in range(i) if names[j] in reads[i])
    notes = []
    for j in sorted(chosen):
        if names[j] in wanted:
            continue
        readers = [names[i] for i in sorted(chosen) if i > j and names[j] in reads[i]]
        notes.append(f"{' and '.join(readers)} read{'s' if len(readers) == 1 else ''} {names[j]}: {verb} it too")
    return chosen, notes


SWEPT_SECTIONS = (("sweep",), ("perturb", "params"), ("sensitivity", "params"))


def _drop_axes(raw, path, gone, prefix, notes):
    """Drop the sweep, perturbation and sensitivity keys of ``raw`` that address a cut entry
    (``controllers.proposed.kp`` once ``proposed`` is cut), saying so in ``notes``."""
    prefixes = [f"{'.'.join(path)}.{n}." for n in gone]

    def hit(k):
        return isinstance(k, str) and any(k.startswith(p) for p in prefixes)

    def dropped(mapping, label):
        for k in [k for k in mapping if hit(k)]:
            del mapping[k]
            notes.append(f"{prefix}{label}{k} dropped (it addresses a cut entry)")

    for section in SWEPT_SECTIONS:
        node = raw
        for part in section:
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            continue
        label = ".".join(section) + "."
        dropped(node, label)
        if section == ("sweep",):
            zips = node.get("zip")
            groups = zips if isinstance(zips, list) else [zips]
            for g in groups:
                if isinstance(g, dict):
                    dropped(g, "sweep.zip: ")
            if isinstance(zips, list):
                node["zip"] = [g for g in zips if g != {}]
            if node.get("zip") in ({}, []):
                del node["zip"]


def apply_cut(raw, cut, label, notes):
    """Keep only ``cut.value``'s entries of the mapping at ``cut.key`` of ``raw`` (in the file's
    order); ``(found, issues)``: found is False when ``raw`` has no such key."""
    path = cut.key.split(".")
    parent, node = None, raw
    for part in path:
        parent, node = node, node.get(part) if isinstance(node, dict) else None
        if node is None:
            return False, []
    if not isinstance(node, dict):
        return True, [(cut.where, f"{label}{cut.key}: expected a mapping of named entries to cut, found "
                                  f"a {type(node).__name__}")]
    missing = [n for n in cut.value if n not in node]
    if missing:
        has = ", ".join(map(str, node)) or "none"
        return True, [(cut.where, f"{label}{cut.key} has no entr{'y' if len(missing) == 1 else 'ies'} "
                                  f"{', '.join(map(repr, missing))} (has: {has}){did_you_mean(missing[0], node)}")]
    gone = [k for k in node if k not in cut.value]
    parent[path[-1]] = {k: v for k, v in node.items() if k in cut.value}
    if gone:
        _drop_axes(raw, path, gone, f"{cut.where}: {label}", notes)
    return True, []
