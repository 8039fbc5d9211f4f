"""The JSON Schema of a config file, generated from the typed models (``rths schema``).

One schema covers the three forms of a file: a tracking study (:class:`rths.study.schema.StudyConfig`),
an identification study (:class:`rths.study.kinds.identify.IdentifyConfig`, ``kind: identify``) and a
multi-study file (``description``, ``defaults``, ``studies: [...]``). It describes the file as a
user writes it, which the models alone do not:

* a controller named after a type may omit ``type`` (``controllers: {im: {}}``, or ``none:``);
* a controller field may be a reference ``{from: PATH | "study:NAME", ...}`` to earlier results
  (``nominal`` with ``order``, ``x0`` with ``estimator``, ``theta0``, ``delay_ms``), or
  ``{from: ..., selected: AXIS}`` for any field;
* in a multi-study file, ``defaults`` is merged into every study, so a study there needs only
  ``study`` (and ``kind: identify`` for an identification);
* a user's block is written ``{block: FILE.py:CLASS, PARAM: ...}`` (a controller, a sensor) or
  ``plant: {block: FILE.py:CLASS, params: {...}}``; the loader resolves it (file, class,
  digest) and the block's own Params validate its parameters, so the schema checks the form only.

It is JSON Schema draft-07 (what yaml-language-server reads): editors that honour the configs'
first line ``# yaml-language-server: $schema=...`` complete keys and flag mistakes while typing.
The loader stays the judge: checks across fields (a sweep's targets, the files a config reads,
the references' results) are only made by ``rths validate``.
"""

import copy
import json

DRAFT = "http://json-schema.org/draft-07/schema#"
_DEFS = "definitions"


def _partial(schema: dict, keep=()) -> dict:
    """The model's schema with only the ``keep`` fields required (defaults fill the rest)."""
    out = copy.deepcopy(schema)
    req = [k for k in out.get("required", []) if k in keep]
    if req:
        out["required"] = req
    else:
        out.pop("required", None)
    return out


def _to_draft7(node):
    """pydantic's 2020-12 forms as draft-07: ``$defs`` refs, ``prefixItems`` tuples; drops the
    OpenAPI ``discriminator`` keyword (validators ignore it; ``oneOf`` decides)."""
    if isinstance(node, list):
        return [_to_draft7(v) for v in node]
    if not isinstance(node, dict):
        return node
    out = {}
    for k, v in node.items():
        if k == "discriminator" and isinstance(v, dict) and "propertyName" in v:
            continue
        if k == "$ref" and isinstance(v, str):
            out[k] = v.replace("#/$defs/", f"#/{_DEFS}/")
        elif k == "prefixItems":
            out["items"] = _to_draft7(v)
            if "items" not in node:
                out["additionalItems"] = False
        else:
            out[k] = _to_draft7(v)
    return out


def _reference_forms():
    from .study.refs import IDENTIFIED_KEYS, IDENTIFIED_VECTORS, STUDY_PREFIX

    src = {"type": "string", "minLength": 1,
           "description": f"a results folder (relative to this config file) or {STUDY_PREFIX}NAME, an earlier "
                          f"study of this file"}
    extra = {"order": {"enum": [1, 2, 3, 4], "default": 2, "description": "nominal model order"},
             "estimator": {"enum": sorted(IDENTIFIED_VECTORS), "default": "kf",
                           "description": "which identified x0: kf (one Kalman pass) or ls (least squares)"}}
    forms = {}
    for key, allowed in IDENTIFIED_KEYS.items():
        forms[key] = {"type": "object", "additionalProperties": False, "required": ["from"],
                      "description": f"{key} from identification results",
                      "properties": {"from": src, **{a: extra[a] for a in sorted(allowed)}}}
    selected = {"type": "object", "additionalProperties": False, "required": ["from", "selected"],
                "description": "the value a `select:` study chose for a sweep axis",
                "properties": {"from": src, "selected": {"type": "string", "minLength": 1,
                                                         "description": "the sweep axis (dotted key)"}}}
    return forms, selected


def config_schema() -> dict:
    """The JSON Schema (draft-07) of an rths config file, as a dict."""
    from pydantic.json_schema import models_json_schema

    from .controllers import CONTROLLER_TYPES
    from .study.kinds import KINDS

    # every kind's model, from the registry: tracking's (StudyConfig), the other kinds of runs
    # (a tracking study with a section: tune, sensitivity) and the kinds of something else (identify)
    _, generated = models_json_schema([(kind.Config, "validation") for kind in KINDS.values()])
    defs = generated["$defs"]
    _user_blocks_as_written(defs)
    forms, selected = _reference_forms()
    for name, form in forms.items():
        defs[f"From_{name}"] = form
    defs["FromSelected"] = selected

    # controller fields: the value, or a reference to earlier results
    controller_models = {}
    for d_name, d in defs.items():
        t = d.get("properties", {}).get("type", {})
        if "const" in t and t["const"] in CONTROLLER_TYPES:
            controller_models[t["const"]] = d_name
            for field, prop in d["properties"].items():
                if field == "type":
                    continue
                refs = [{"$ref": f"#/$defs/From_{field}"}] if field in forms else []
                d["properties"][field] = {"anyOf": [_strip_meta(prop), *refs, {"$ref": "#/$defs/FromSelected"}],
                                          **_meta(prop)}

    # controllers: `type` may be omitted when the name is a type
    study = defs["StudyConfig"]
    ctrl_prop = study["properties"]["controllers"]
    defs["ControllerSpec"] = ctrl_prop["additionalProperties"]
    typed = {"$ref": "#/$defs/ControllerSpec"}
    ctrl_prop["additionalProperties"] = typed
    ctrl_prop["properties"] = {}
    for t, d_name in controller_models.items():
        untyped = _partial(defs[d_name])
        untyped["description"] = f"a {t} controller (`type: {t}` may be omitted under this name)"
        defs[f"{d_name}_untyped"] = untyped
        ctrl_prop["properties"][t] = {"anyOf": [{"type": "null"}, {"$ref": f"#/$defs/{d_name}_untyped"}, typed]}
    ctrl_prop["description"] = ("NAME: controller; `type` may be omitted when NAME is a type "
                                f"({', '.join(CONTROLLER_TYPES)})")
    run_kinds, other_kinds = _kinds()
    for robust in run_kinds.values():  # the same controllers in a tune or sensitivity study
        defs[robust]["properties"]["controllers"] = copy.deepcopy(ctrl_prop)

    # a multi-study file: defaults merged into every study
    defs["StudyConfig_partial"] = _partial(study, keep=("study",))
    for other in other_kinds.values():
        defs[f"{other}_partial"] = _partial(defs[other], keep=("study", "kind"))
    for kind, robust in run_kinds.items():
        defs[f"{robust}_partial"] = _partial(defs[robust], keep=("study", "kind", kind))
    study_item = _kinds_or(other_kinds, _kinds_or(run_kinds, {"$ref": "#/$defs/StudyConfig_partial"}, "_partial"),
                           "_partial")
    defaults = _partial(study)
    for other in other_kinds.values():
        defaults["properties"] = {**copy.deepcopy(defs[other]["properties"]), **defaults["properties"]}
    for kind, robust in run_kinds.items():
        if kind in defs[robust]["properties"]:  # its section
            defaults["properties"][kind] = copy.deepcopy(defs[robust]["properties"][kind])
    defaults["properties"]["kind"] = {"enum": ["tracking", *other_kinds, *run_kinds], "type": "string"}
    defaults["properties"].pop("study", None)
    defaults["title"] = "Defaults"
    defaults["description"] = "settings merged into every study of the file (a study's own keys win)"
    defs["Defaults"] = defaults
    defs["StudyFile"] = {
        "title": "StudyFile", "type": "object", "additionalProperties": False, "required": ["studies"],
        "description": "several studies, run in order; a later one may use an earlier one's results "
                       "({from: \"study:NAME\"})",
        "properties": {
            "description": {"type": "string", "title": "Description"},
            "defaults": {"$ref": "#/$defs/Defaults"},
            "studies": {"type": "array", "minItems": 1, "items": study_item, "title": "Studies"},
        },
    }
    schema = {
        "$schema": DRAFT,
        "title": "rths config",
        "description": "An rths study config (generated by `rths schema` from rths's typed models): a tracking "
                       "study, an identification study (kind: identify), a tune (kind: tune), a sensitivity study "
                       "(kind: sensitivity) or a multi-study file (studies: [...]).",
        "if": {"required": ["studies"]},
        "then": {"$ref": "#/$defs/StudyFile"},
        "else": _kinds_or(other_kinds, _kinds_or(run_kinds, {"$ref": "#/$defs/StudyConfig"})),
        "$defs": dict(sorted(defs.items())),
    }
    schema = _to_draft7(schema)
    schema[_DEFS] = schema.pop("$defs")
    return schema


def _kinds():
    """({kind: its model's name} of the kinds of runs besides tracking, {kind: model name} of the
    others), from the registry (rths.study.kinds)."""
    from .study.kinds import KINDS

    runs = {k.name: k.Config.__name__ for k in KINDS.values() if k.runs_study and k.name != "tracking"}
    other = {k.name: k.Config.__name__ for k in KINDS.values() if not k.runs_study}
    return runs, other


def _is_kind(kind):
    return {"required": ["kind"], "properties": {"kind": {"const": kind}}}


def _kinds_or(kinds, otherwise, suffix=""):
    """``if kind: tune then TuneConfig else if kind: sensitivity ... else otherwise`` for ``kinds``
    ({kind: model name}), in their order."""
    node = otherwise
    for kind, model in reversed(list(kinds.items())):
        node = {"if": _is_kind(kind), "then": {"$ref": f"#/$defs/{model}{suffix}"}, "else": node}
    return node


USER_BLOCK = "UserBlockSpec"  # the resolved form (rths.blocks.user); files hold a reference instead


def _user_blocks_as_written(defs):
    """User blocks as a file writes them: ``{block: REF, PARAM: ...}`` for controllers and sensors,
    ``plant.block: REF`` with ``plant.params``; the resolved model is not a file form."""
    if USER_BLOCK not in defs:
        return
    ref = {"type": "string", "minLength": 1,
           "description": "FILE.py:CLASS (the file relative to this config) or an installed entry point (rths.blocks)"}
    defs["UserBlockRef"] = {
        "title": "UserBlock", "type": "object", "required": ["block"], "additionalProperties": True,
        "properties": {"block": ref},
        "description": "a user's block: `block: FILE.py:CLASS`; the other keys are its parameters, validated by "
                       "the block's own Params when the config is loaded",
    }
    plant = defs.get("PlantParams", {}).get("properties", {})
    if "block" in plant:
        plant["block"] = {"anyOf": [ref, {"type": "null"}], **_meta(plant["block"])}
        plant["params"] = {"type": "object", "description": "a plant block's parameters (with plant.block)"}
    del defs[USER_BLOCK]
    _replace_refs(defs, f"#/$defs/{USER_BLOCK}", "#/$defs/UserBlockRef")


def _replace_refs(node, old, new):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "$ref" and v == old:
                node[k] = new
            else:
                _replace_refs(v, old, new)
    elif isinstance(node, list):
        for v in node:
            _replace_refs(v, old, new)


_META = ("title", "description", "default")


def _meta(prop):
    return {k: prop[k] for k in _META if k in prop}


def _strip_meta(prop):
    return {k: v for k, v in prop.items() if k not in _META}


def schema_text() -> str:
    """The schema as ``rths schema`` prints it (and ``rths/examples/schema.json`` holds it)."""
    return json.dumps(config_schema(), indent=2, ensure_ascii=False) + "\n"
