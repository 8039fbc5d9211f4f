"""What measured files may hold: formats, roles, units and their names (shared by the readers)."""

from __future__ import annotations

import re

TEXT_EXTENSIONS = (".csv", ".txt", ".dat", ".tsv", ".asc", ".lvm", ".text")
MAT_EXTENSIONS = (".mat",)
PARQUET_EXTENSIONS = (".parquet", ".pq")
FORMATS = "CSV / text (" + ", ".join(TEXT_EXTENSIONS) + "), MATLAB .mat (v5), Parquet (.parquet)"

DISPLACEMENT_ROLES = ("desired", "command", "measured")
BASE_ROLES = ("time", "desired", "command", "measured", "force")
ROLE_PATTERN = re.compile(r"^(time|desired|command|measured|force|ns_floor[1-9]\d*|ref_floor[1-9]\d*)$")

LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
FORCE_UNITS = {"N": 1.0, "kN": 1e3}
TIME_UNITS = {"s": 1.0, "ms": 1e-3}
_ALL_UNITS = {**{u.lower(): ("length", u) for u in LENGTH_UNITS}, **{u.lower(): ("force", u) for u in FORCE_UNITS},
              **{u.lower(): ("time", u) for u in TIME_UNITS}}
# recognised but not supported: named in the error instead of guessed
_OTHER_UNITS = {"cm", "um", "µm", "in", "inch", "ft", "lbf", "kip", "kips", "v", "mv", "min", "us", "µs", "hz"}

# normalised column names (unit decoration removed) that identify a role: (strong, weak).
# One strong match is taken; with none, one weak match; two candidates of a tier are an error.
SYNONYMS = {
    "time": (("t", "time", "zeit"), ("seconds", "sec")),
    "desired": (("d", "desired", "target", "setpoint", "set_point", "d_des", "d_desired", "desired_displacement",
                 "target_displacement", "d_target", "xd", "x_d"), ()),
    "command": (("dc", "d_c", "command", "cmd", "commanded", "command_displacement", "d_cmd", "xc", "x_c"),
                ("drive", "u", "input")),
    "measured": (("dm", "measured", "measured_displacement", "d_meas", "dmeas", "lvdt"),
                 ("displacement", "disp", "feedback", "response", "x", "y", "position", "pos", "stroke", "output")),
    "force": (("force", "load", "load_cell", "loadcell", "damper_force", "fm"), ("f",)),
}
_FLOOR = re.compile(r"^(ns|ref)_?floor_?(\d+)$")

_NUMBER = re.compile(r"^[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?$")
_NAN_TOKENS = frozenset({"", "nan", "-nan", "+nan", "na", "n/a", "#n/a", "null", "none"})
_INF = re.compile(r"^[+-]?(inf|infinity)$", re.IGNORECASE)
_COMMENT = ("#", "%", "//")


# ----------------------------------------------------------------------------------------------
# units and names


def _unit_token(tok: str):
    """('length' | 'force' | 'time', canonical unit) for a unit token such as ``mm``, ``[kN]``;
    ('other', tok) for a unit rths does not take; None for something that is not a unit.
    An empty token or ``-`` is ('none', '')."""
    t = tok.strip().strip("[](){}").strip()
    if t in ("", "-"):
        return ("none", "")
    low = t.lower()
    if low in _ALL_UNITS:
        kind, canon = _ALL_UNITS[low]
        return kind, canon
    if low in _OTHER_UNITS:
        return ("other", t)
    return None


_DECOR = re.compile(r"^(?P<base>.*?)\s*(?:[\[(\{]\s*(?P<u1>[^\])\}]*?)\s*[\])\}]|\s+in\s+(?P<u2>[A-Za-zµ]+))\s*$")
_SUFFIX = re.compile(r"^(?P<base>.+?)_(?P<u>mm|m|kn|n|ms|s)$", re.IGNORECASE)


def split_unit(name: str):
    """(base name, unit token or None): ``disp [mm]`` -> (``disp``, ``mm``); ``dm_m`` -> (``dm``, ``m``)."""
    m = _DECOR.match(name)
    if m and (m.group("u1") is not None or m.group("u2") is not None):
        unit = m.group("u1") if m.group("u1") is not None else m.group("u2")
        if _unit_token(unit) is not None:
            return m.group("base").strip(), unit.strip()
    m = _SUFFIX.match(name.strip())
    if m:
        return m.group("base"), m.group("u")
    parts = name.strip().rsplit(" ", 1)
    token = _unit_token(parts[1]) if len(parts) == 2 else None
    if token is not None and token[0] in ("length", "force", "time") and parts[1] == parts[1].strip("[](){}"):
        return parts[0].strip(), parts[1]
    return name.strip(), None


def normalise(name: str) -> str:
    base, _ = split_unit(name)
    return re.sub(r"[^a-z0-9]+", "_", base.lower()).strip("_")
