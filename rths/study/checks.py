"""Checks of the raw config that read files or follow names: sweep targets, signal and record
files (read once before any run, so a bad file fails early)."""

from ..errors import InputFileError
from ..signals import read_displacement_csv, resolve
from .locations import _line_of, _where, did_you_mean
from .raw import dotted_problem


def _check_sweep_targets(raw, lines, source):
    issues = []
    sweep = raw.get("sweep") if isinstance(raw.get("sweep"), dict) else {}
    keyed = [(k, ("sweep", k)) for k in sweep if k != "zip"]
    zips = sweep.get("zip")
    for i, z in enumerate(zips if isinstance(zips, list) else [zips] if zips is not None else []):
        path = ("sweep", "zip", i) if isinstance(zips, list) else ("sweep", "zip")
        keyed += [(k, path + (k,)) for k in (z if isinstance(z, dict) else {})]
    for key, path in keyed:
        parts = str(key).split(".")
        where = f"{_where(source, _line_of(lines, path))}: sweep.{key}"
        if parts[0] == "sweep" or parts[0] == "study":
            issues.append((where, f"cannot sweep {parts[0]!r}"))
        elif parts[0] in ("signals", "controllers") or parts[:2] == ["vrths", "records"]:
            group = parts[:2] if parts[0] == "vrths" else parts[:1]
            node = raw
            for g in group:
                node = node.get(g) if isinstance(node, dict) else None
            names = node if isinstance(node, dict) else {}
            rest = parts[len(group):]
            if len(rest) < 2:
                issues.append((where, f"expected {'.'.join(group)}.NAME.FIELD"))
            elif rest[0] not in names:
                issues.append((where, f"no {group[-1][:-1]} named {rest[0]!r} (have: {', '.join(map(str, names))})"
                                      f"{did_you_mean(rest[0], names)}"))
    # a key through a list (sensors.0.enabled) names one of its elements (perturb.params and
    # sensitivity.params: the schema's check, which looks at the validated values)
    for key, path in keyed:
        problem = dotted_problem(raw, str(key))
        if problem:
            issues.append((f"{_where(source, _line_of(lines, path))}: {'.'.join(path)}", problem))
    return issues


def _check_signal_files(raw, lines, source, base_dir):
    """Every signal and record file is read once before any run, so a bad file fails early."""
    from ..ground_motions import read_record

    issues = []

    def check(path_key, reader, name_for_error=None):
        *prefix, _ = path_key
        node = raw
        for part in prefix:
            node = node.get(part) if isinstance(node, dict) else None
        path = node.get("path") if isinstance(node, dict) else None
        if not isinstance(path, str):
            return
        try:
            reader(resolve(path, base_dir), node)
        except InputFileError as exc:
            where = _where(source, _line_of(lines, path_key))
            label = f"record {name_for_error!r}: " if name_for_error else ""
            issues.append((f"{where}: {'.'.join(path_key)}", label + str(exc)))
        except OSError as exc:  # a path the system refuses to look at (a name too long, ...)
            where = _where(source, _line_of(lines, path_key))
            issues.append((f"{where}: {'.'.join(path_key)}", f"{resolve(path, base_dir)}: cannot read the file "
                                                             f"({exc.strerror or exc})"))

    def read_csv(path, node):
        read_displacement_csv(path)

    def read_rec(path, node):
        var = node.get("variable") if isinstance(node.get("variable"), str) else None
        read_record(path, var)

    sigs = raw.get("signals")
    for name, spec in (sigs.items() if isinstance(sigs, dict) else []):
        if isinstance(spec, dict) and spec.get("type") == "csv":
            check(("signals", name, "path"), read_csv)
        elif isinstance(spec, dict) and spec.get("type") == "reference_response":
            rec = spec.get("record")
            if isinstance(rec, dict) and rec.get("type") == "file":
                check(("signals", name, "record", "path"), read_rec, name)
    vr = raw.get("vrths")
    recs = vr.get("records") if isinstance(vr, dict) else None
    for name, spec in (recs.items() if isinstance(recs, dict) else []):
        if isinstance(spec, dict) and spec.get("type") == "file":
            check(("vrths", "records", name, "path"), read_rec, name)
    return issues
