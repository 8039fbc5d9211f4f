"""References to earlier results: ``{from: PATH | study:NAME, ...}`` in controller settings
(identified models, x0, theta0, the PE delay, a selected sweep value)."""

from pathlib import Path

from ..errors import InputFileError
from ..identification.results import load_identified_nominal, load_identified_scalar, load_identified_vector
from ..results.layout import BEST_FILE, SELECTION_FILE
from ..signals import resolve
from ..sweep import SweepError, sweep_groups
from .locations import _line_of, _where, did_you_mean

IDENTIFIED_VECTORS = {"kf": "x0_kf", "ls": "x0_ls"}


# controller keys that can name an identification result: key -> the keys allowed beside `from`
IDENTIFIED_KEYS = {"nominal": {"order"}, "x0": {"estimator"}, "theta0": set(), "delay_ms": set()}


STUDY_PREFIX = "study:"


class _RefContext:
    """Where ``study:NAME`` references point, and whether placeholders stood in for them."""

    def __init__(self, out_dir=None, earlier=(), entries=()):
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.earlier = [n for n in earlier if isinstance(n, str)]
        self.entries = entries
        self.deferred = False

    def target(self, ref: str, base_dir: Path):
        """(path, earlier study name or None); raises ValueError for an unknown study."""
        if not ref.startswith(STUDY_PREFIX):
            return resolve(ref, base_dir), None
        name = ref[len(STUDY_PREFIX):]
        if name not in self.earlier:
            raise ValueError(f"no earlier study named {name!r} in this file "
                             f"(have: {', '.join(self.earlier) or 'none'})")
        return (self.out_dir or Path("results")) / name, name

    def earlier_sweep_value(self, name, key):
        for raw, _ in self.entries:
            if raw.get("study") == name and raw.get("kind") == "tune":
                return _tuned_placeholder(raw, key)
            if raw.get("study") == name:
                try:
                    keys_rows = sweep_groups(raw.get("sweep") or {})
                except SweepError:
                    return None
                for keys, rows in keys_rows:
                    if key in keys:
                        return rows[0][keys.index(key)]
        return None


MAX_PLACEHOLDER_Q = 64
"""A placeholder vector has the controller's q entries when q is an integer up to this (every
controller's q is at most 8); else 4, and the controller's validation reports q."""


def _placeholder(key, ref, spec):
    """A valid stand-in for a reference to results that do not exist yet (validation only)."""
    from ..nominal import PAPER_TABLE4

    q = spec.get("q", 4)
    if type(q) is not int or not 1 <= q <= MAX_PLACEHOLDER_Q:
        q = 4  # the field's own validation names a q that is not one (1e30, 10**30, -1)
    if key == "nominal":
        num, den = PAPER_TABLE4.get(ref.get("order", 2), PAPER_TABLE4[2])
        return {"numerator": list(num), "denominator": list(den), "source": "placeholder"}
    if key == "x0":
        return [0.0] * q
    if key == "theta0":
        return [1.0] + [0.5] * (q - 1)
    return 1.0


def _tuned_placeholder(raw, key):
    """A stand-in for a value an earlier tune study will choose: the configured value (else the
    range's low end or first choice); None when that tune does not tune ``key``."""
    tune = raw.get("tune") if isinstance(raw.get("tune"), dict) else {}
    params = tune.get("params") if isinstance(tune.get("params"), dict) else {}
    parts = key.split(".")
    if len(parts) != 3 or parts[0] != "controllers" or parts[1] != tune.get("controller") or parts[2] not in params:
        return None
    spec = (raw.get("controllers") or {}).get(parts[1])
    if isinstance(spec, dict) and isinstance(spec.get(parts[2]), (int, float, str)):
        return spec[parts[2]]
    rng = params[parts[2]] if isinstance(params[parts[2]], dict) else {}
    return rng.get("low", (rng.get("choices") or [None])[0])


def _exists(path) -> bool:
    try:
        return path.exists()
    except OSError:  # a name the system refuses (too long): no results there yet
        return False


def _read_selection(path, axis):
    import json

    f = Path(path) / SELECTION_FILE
    if not f.is_file() and (Path(path) / BEST_FILE).is_file():
        f = Path(path) / BEST_FILE  # a tune's: {params, axes, ...}
    if not f.is_file():
        raise InputFileError(f, "selection not found (expected a study run with `select:`, or a tune's best.json)")
    try:
        sel = json.loads(f.read_bytes())
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise InputFileError(f, f"not valid JSON ({exc})") from None
    axes = sel.get("axes") if isinstance(sel, dict) else None
    if not isinstance(axes, dict):
        raise InputFileError(f, "expected {axes: {AXIS: value}} (a selection written by `select:` or `rths tune`)")
    if axis not in axes:
        raise InputFileError(f, f"no selected value for {axis!r} (has {sorted(axes)})")
    return axes[axis]


def _resolve_one(spec, name, key, ref, lines, source, base_dir, refs):
    """Resolve the reference ``ref`` of ``controllers.NAME.KEY`` in place; returns its issues."""
    issues = []
    path = ("controllers", name, key)
    where = f"{_where(source, _line_of(lines, path + ('from',)))}: controllers.{name}.{key}"
    allowed = {"from", "selected"} if "selected" in ref else IDENTIFIED_KEYS.get(key, set()) | {"from"}
    if key not in IDENTIFIED_KEYS and "selected" not in ref:
        issues.append((where, f"{{from: ...}} is accepted by {', '.join(IDENTIFIED_KEYS)}, "
                              f"or by any field with `selected: AXIS`"))
        return issues
    if set(ref) - allowed or not isinstance(ref["from"], str):
        extra = sorted(map(str, set(ref) - allowed))
        issues.append((where, f"expected {{{', '.join(sorted(allowed))}}}, found keys {sorted(map(str, ref))}"
                              + (f" (unknown key {extra[0]!r}{did_you_mean(extra[0], allowed)})" if extra else
                                 f"; from: expected a path or study:NAME, found {ref['from']!r}")))
        return issues
    order, est = ref.get("order", 2), ref.get("estimator", "kf")
    if key == "nominal" and (type(order) is not int or order not in (1, 2, 3, 4)):
        issues.append((f"{where}.order", f"expected 1, 2, 3 or 4, found {order!r}"))
        return issues
    if key == "x0" and (not isinstance(est, str) or est not in IDENTIFIED_VECTORS):
        issues.append((f"{where}.estimator", f"expected kf or ls, found {est!r}"))
        return issues
    if "selected" in ref and not isinstance(ref["selected"], str):
        issues.append((f"{where}.selected", f"expected a sweep axis (dotted key), found {ref['selected']!r}"))
        return issues
    try:
        target, study_name = refs.target(ref["from"], base_dir)
    except ValueError as exc:
        issues.append((f"{where}.from", str(exc)))
        return issues
    if study_name is not None and not _exists(target):
        # an earlier study of this file that has not run yet
        refs.deferred = True
        if "selected" in ref:
            value = refs.earlier_sweep_value(study_name, ref["selected"])
            if value is None:
                issues.append((f"{where}.selected", f"study {study_name!r} does not sweep {ref['selected']!r}"))
                return issues
            spec[key] = value
        else:
            spec[key] = _placeholder(key, ref, spec)
        return issues
    try:
        if "selected" in ref:
            spec[key] = _read_selection(target, ref["selected"])
        elif key == "nominal":
            num, den = load_identified_nominal(target, order)
            spec[key] = {"numerator": num, "denominator": den,
                         "source": f"{ref['from']} (order {order})"}
        elif key == "x0":
            spec[key] = load_identified_vector(target, IDENTIFIED_VECTORS[est])
        elif key == "theta0":
            spec[key] = load_identified_vector(target, "kfadc_theta0")
        else:
            spec[key] = load_identified_scalar(target, "pe_delay_ms")
    except InputFileError as exc:
        issues.append((f"{where}.from", str(exc)))
    except OSError as exc:  # a path the system refuses to look at (a name too long, ...)
        issues.append((f"{where}.from", f"{target}: cannot read the results ({exc.strerror or exc})"))
    return issues

def _resolve_identified(raw, lines, source, base_dir, refs=None):
    """Replace ``{from: PATH, ...}`` references to earlier results by their numbers.

    ``nominal: {from: PATH, order: N}`` becomes explicit coefficients (with ``source``);
    ``x0: {from: PATH, estimator: kf | ls}`` the identified additive-error vector;
    ``theta0: {from: PATH}`` the KF-ADC taps; ``delay_ms: {from: PATH}`` the PE delay;
    any field ``{from: PATH, selected: AXIS}`` the value a ``select:`` study chose. PATH is a
    results folder (relative to the config) or ``study:NAME``, an earlier study of the same
    file. A reference that cannot be read is an issue naming the config line and the file.
    """
    refs = refs or _RefContext()
    issues = []
    ctrls = raw.get("controllers")
    for name, spec in (ctrls.items() if isinstance(ctrls, dict) else []):
        if not isinstance(spec, dict):
            continue
        for key, ref in list(spec.items()):
            if not (isinstance(ref, dict) and "from" in ref):
                continue
            found = _resolve_one(spec, name, key, ref, lines, source, base_dir, refs)
            if found:  # reported here, not again by the schema: a stand-in (or the field's default) meanwhile
                issues += found
                if key in IDENTIFIED_KEYS:
                    spec[key] = _placeholder(key, ref if isinstance(ref.get("order"), int) else {}, spec)
                else:
                    spec.pop(key, None)
    return issues
