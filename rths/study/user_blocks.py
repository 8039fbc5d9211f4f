"""A user's blocks in the raw config (controllers, ``plant.block``, ``sensors``), resolved and
their parameters validated by the block's own schema (see :mod:`rths.blocks.user`)."""

from pydantic import ValidationError

from ..errors import RthsError
from .locations import _format_error, _line_of, _where


def _params_model(spec, base_dir):
    """The ``Params`` model of the block ``spec`` names (for an unknown key's "did you mean"), or None."""
    from ..blocks.user import find_block

    try:
        return find_block(spec.get("block"), base_dir)[0].Params
    except Exception:  # noqa: BLE001 - a suggestion only
        return None


def _resolve_blocks(raw, lines, source, base_dir):
    """Replace every ``{block: REF, ...}`` (controllers, ``plant.block`` with ``plant.params``,
    ``sensors``) by the resolved user block, its parameters validated by the block's own schema;
    in place, so call it on a copy of the raw config. Returns the issues."""
    from ..blocks.user import resolve_block

    issues = []

    def resolve(path, spec, kind, params_path):
        try:
            return resolve_block(spec, kind, base_dir)
        except (RthsError, OSError) as exc:  # a block that cannot be found, loaded or inlined
            issues.append((f"{_where(source, _line_of(lines, path + ('block',)))}: {'.'.join(map(str, path))}.block",
                           str(exc)))
        except ValidationError as exc:
            params = _params_model(spec, base_dir)
            for err in exc.errors():
                loc = params_path + tuple(err["loc"])
                issues.append((f"{_where(source, _line_of(lines, loc))}: {'.'.join(map(str, loc))}",
                               _format_error(err, params)))
        return None

    ctrls = raw.get("controllers")
    for name, spec in (ctrls.items() if isinstance(ctrls, dict) else []):
        if isinstance(spec, dict) and "block" in spec:
            done = resolve(("controllers", name), spec, "controller", ("controllers", name))
            ctrls[name] = done if done is not None else {"type": "none"}  # reported: not again by the schema
    plant = raw.get("plant")
    if isinstance(plant, dict) and "block" in plant and not isinstance(plant["block"], dict):
        builtin = sorted(set(plant) & {"model", "actuator"})
        if builtin:  # plant.damper stays: it is the specimen of a vRTHS reference structure
            issues.append((f"{_where(source, _line_of(lines, ('plant', builtin[0])))}: plant.{builtin[0]}",
                           "applies to the built-in plants; a plant block takes its parameters in plant.params"))
        params = plant.get("params", {})
        if not isinstance(params, dict):
            issues.append((f"{_where(source, _line_of(lines, ('plant', 'params')))}: plant.params",
                           f"expected a mapping of the block's parameters, found {params!r}"))
        else:
            done = resolve(("plant",), {"block": plant["block"], **params}, "plant", ("plant", "params"))
            plant.pop("params", None)
            plant["block"] = done
    elif isinstance(plant, dict) and "params" in plant:
        issues.append((f"{_where(source, _line_of(lines, ('plant', 'params')))}: plant.params",
                       "holds a plant block's parameters; expected plant.block: FILE.py:CLASS beside it"))
    sensors = raw.get("sensors")
    if sensors is not None and not isinstance(sensors, list):
        issues.append((f"{_where(source, _line_of(lines, ('sensors',)))}: sensors",
                       "expected a list of sensor blocks ({block: FILE.py:CLASS, ...})"))
    for i, spec in enumerate(sensors if isinstance(sensors, list) else []):
        if isinstance(spec, dict) and "block" in spec:
            done = resolve(("sensors", i), spec, "sensor", ("sensors", i))
            sensors[i] = done
    return issues
