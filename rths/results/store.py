"""The run store: one self-checking file per configured run, and the rule that decides reuse.

``DIR/<study>/runs/<run_id>.json`` holds::

    format       RUN_FORMAT
    run_id       the identity of the configured run (study, case and controller names, sweep point)
    identity     those names and the sweep point, as the id hashes them
    params       the full resolved parameters the numbers were computed from
    code         the fingerprint of the code that computed them (and rths / library versions)
    result       the indicators, status, message and timings (no names: those come from the config)
    sha256       checksum of everything above (canonical JSON)

A stored run is reused only when its file is intact (parses, has this shape, checksum holds),
its parameters and code fingerprint equal the current run's, and it did not end in ``error``.
Anything else is recomputed and the file replaced; an unreadable file is never fatal.
"""

import hashlib
import json
import platform
from functools import lru_cache
from pathlib import Path

from ..status import FAILED_STATUSES

RUN_FORMAT = "rths-run/2"
RUNS_FOLDER = "runs"

# the package's files that cannot move a number: the command line and the rendering of results
# (the configs shipped as examples reach a run through its parameters; bundled.py finds them,
# json_schema.py describes them)
_NOT_RESULT_SOURCES = ("cli", "cli.py", "__main__.py", "commands", "examples", "figures", "bundled.py",
                       "json_schema.py")
_FINGERPRINT_LIBRARIES = ("numpy", "numba", "scipy")


def canonical_json(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


def digest(obj, n=16) -> str:
    """Short sha256 of the canonical JSON of ``obj``."""
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()[:n]


def _result_sources(root: Path):
    for path in sorted(root.rglob("*")):
        rel = path.relative_to(root)
        if not path.is_file() or "__pycache__" in rel.parts or path.suffix in (".pyc", ".pyo"):
            continue
        if rel.parts[0] in _NOT_RESULT_SOURCES:
            continue
        yield rel, path


@lru_cache(maxsize=1)
def code_fingerprint() -> dict:
    """What computed a result: a hash of every package file that can move a number (all of
    ``rths`` but the CLI, the commands that render results and the example configs), the
    rths version, and the versions of the libraries that compute (numpy, numba, scipy)."""
    import importlib.metadata as md

    from .. import __version__

    root = Path(__file__).resolve().parents[1]  # the rths package
    h = hashlib.sha256()
    for rel, path in _result_sources(root):
        h.update(rel.as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    libs = {"python": ".".join(platform.python_version_tuple()[:2])}
    for name in _FINGERPRINT_LIBRARIES:
        try:
            libs[name] = md.version(name)
        except md.PackageNotFoundError:  # pragma: no cover - a hard dependency
            libs[name] = "absent"
    return {"sources": h.hexdigest()[:16], "rths": __version__, "libraries": libs}


def run_path(runs_dir: Path, run_id: str) -> Path:
    return Path(runs_dir) / f"{run_id}.json"


def encode_run(run: dict, result: dict, code: dict) -> bytes:
    """The bytes of a run file for ``run`` (an expanded run) and its ``result``."""
    rec = {"format": RUN_FORMAT, "run_id": run["run_id"], "identity": run["identity"],
           "params": run["params"], "code": code, "result": result}
    rec["sha256"] = hashlib.sha256(canonical_json(rec).encode()).hexdigest()
    return canonical_json(rec).encode()


# reasons a stored file is not reused (``None``: reuse it)
ABSENT, CORRUPT, STALE_PARAMS, STALE_CODE, RETRY_ERROR = "absent", "corrupt", "params", "code", "error"


def read_run(path: Path):
    """The stored record, or ``None`` when the file is absent, unreadable or fails its checks."""
    try:
        rec = json.loads(Path(path).read_bytes())
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return None
    if not isinstance(rec, dict) or rec.get("format") != RUN_FORMAT:
        return None
    if not isinstance(rec.get("sha256"), str) or not isinstance(rec.get("result"), dict) \
            or not isinstance(rec.get("params"), dict) or not isinstance(rec.get("code"), dict):
        return None
    body = {k: v for k, v in rec.items() if k != "sha256"}
    if hashlib.sha256(canonical_json(body).encode()).hexdigest() != rec["sha256"]:
        return None
    result = rec["result"]
    if not isinstance(result.get("status"), str):
        return None
    return rec


def reuse_verdict(rec, run: dict, code: dict, path_exists: bool):
    """``None`` when ``rec`` (from :func:`read_run`) may stand for ``run``; else the reason."""
    if rec is None:
        return CORRUPT if path_exists else ABSENT
    if rec.get("run_id") != run["run_id"] or canonical_json(rec["params"]) != canonical_json(run["params"]):
        return STALE_PARAMS
    if canonical_json(rec["code"]) != canonical_json(code):
        return STALE_CODE
    if rec["result"]["status"] in FAILED_STATUSES:  # a run that raised runs again
        return RETRY_ERROR
    return None


def run_identity(study: str, case: str, controller: str, point: dict) -> dict:
    """What a configured run is: its study, case (signal or vRTHS case) and controller names
    and the values of the sweep axes that apply to it. Two runs are the same configured run
    exactly when these are equal; what they compute is their ``params``."""
    return {"study": study, "case": case, "controller": controller, "point": point}


def run_id_of(identity: dict) -> str:
    """Stable id of a configured run: a hash of its :func:`run_identity`.

    Changing a parameter (a gain, a plant constant) keeps the id; the stored run is then stale
    and recomputed (see :mod:`this module`). Editing one controller never touches another's ids.
    """
    return digest(identity)
