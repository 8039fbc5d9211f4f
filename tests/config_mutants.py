"""Mutants of rths configs, for fuzzing the config loader (tests/test_config_fuzz.py and
scripts/config_fuzz.py).

* :func:`build_corpus`: a folder of seeds, every bundled example (rths/examples/*.yaml, their
  perturbation and sensitivity samples cut to a few) and feature-rich configs of our own (sweeps with
  zip and ranges, perturb, sensors, a user block, the benchmark's partitioned vRTHS with its protocol
  keys, cross-study references, chirp and sine records), with the data files, the user block and an
  identification result (written directly: no simulation runs) they read.
* :func:`mutate`: one seeded mutant of a seed: its values or structure changed, its bytes edited,
  ``--set``, ``--only`` and ``--study`` items made from its own keys (list elements included).
* :func:`check`: load the mutant as ``rths validate`` does and sort the outcome: ``loaded``, ``refused``
  (rths's own error, naming the file or the command line), or a defect: ``raw`` (an internal exception,
  with its site: what reaches the loader's catch-all), ``catch-all`` (the catch-all's message, when it
  is on), ``unplaced`` (an issue that names no file or command-line item) or ``slow``.
"""

import contextlib
import io
import json
import math
import random
import re
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from helpers import DOC_EXAMPLES, ROOT, key_paths

CATCH_ALL_SWITCH = "RTHS_NO_CATCH_ALL"  # rths.study.locations: 1 turns the loader's catch-all off

FEATURES = """\
study: features
description: every feature of a tracking study
sample_rate_hz: 512
substeps: 2
seed: 7
save_histories: [tri, syn]
plant:
  actuator: {m: 80}
  damper: {i: 0.5}
  stroke_limit: 0.1
  error_limit: 0.05
  sensor_noise: {displacement_rms_m: 1.0e-6, force_rms_n: 1.0}
indicators:
  profile: silva2020
  window: {start_s: 0.1, end_s: 0.9}
  max_lag_ms: 20
signals:
  tri: {type: csv, path: data/tri.csv, scale: 1.0}
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0, ramp_s: 0.2}
  dis1:
    type: reference_response
    record: {type: file, path: data/rec.csv}
    pga_g: 0.3
    floor: 2
controllers:
  none: {}
  im: {nominal: {paper_table4: 3}, spacing: 2}
  mine: {type: aem_ac, q: 3, x0: [0.0, 0.1, 0.0], P0: [1, 2, 3], qf_x0: 2.0}
  proposed: {kp: 1.5, ki: 0.5, integral: raw, x0: paper_eq24}
  pe: {order: 2, delay_ms: 20}
  kf_adc: {q: 3, theta0: [1.0, 0.5, 0.25], P0: 0.1}
vrths:
  structure: {preset: paper_3story}
  integrator: zoh
  bound_m: 0.5
  records:
    syn: {type: synthetic, seed: 3, duration_s: 1.0}
    rec: {type: file, path: data/rec.csv}
  scaling: {pga_g: [0.2, 0.4]}
  pad_s: 0.5
sweep:
  controllers.proposed.kp: {start: 0.5, stop: 2.0, step: 0.5}
  plant.actuator.m: [70, 90]
  zip:
    controllers.proposed.qf_P0: [0.8, 1.2]
    controllers.proposed.qf_R: [5.0, 10.0]
perturb:
  samples: 2
  params:
    plant.actuator.K_a: {dist: uniform, rel: 0.1}
    plant.damper.C: {dist: normal, rel_std: 0.05}
select: {minimize: j2_nrms_pct, controller: proposed}
"""

MULTI = """\
description: studies that feed each other
defaults: &defaults
  sample_rate_hz: 1024
  substeps: 2
studies:
  - study: ident
    kind: identify
    identification:
      signal: {type: chirp, f0_hz: 0.5, f1_hz: 8.0, amplitude_m: 0.005, duration_s: 4}
      orders: [1, 2]
      delay_test: {frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 2}
      error_model: {nominal_order: 2, q: 4}
  - study: gains
    <<: *defaults
    signals:
      sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}
    controllers:
      proposed: &prop
        nominal: {from: "study:ident", order: 2}
        x0: {from: "study:ident", estimator: kf}
    sweep:
      zip:
        controllers.proposed.kp: [0.5, 1.0]
        controllers.proposed.ki: [0.0, 0.1]
    select: {minimize: j3_peak_pct}
  - study: use
    signals:
      chirp: {type: chirp, f0_hz: 0.5, f1_hz: 5.0, amplitude_m: 0.005, duration_s: 1.0}
    controllers:
      proposed:
        <<: *prop
        kp: {from: "study:gains", selected: controllers.proposed.kp}
      pe: {delay_ms: {from: "study:ident"}}
      kf_adc: {theta0: {from: "study:ident"}}
"""

FROM_FOLDER = """\
study: from_folder
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}
controllers:
  im: {nominal: {from: ident_out/ident, order: 1}}
  aem_ac: {nominal: {from: ident_out/ident, order: 2}, x0: {from: ident_out/ident, estimator: ls}}
  pe: {delay_ms: {from: ident_out/ident}}
"""

BENCHMARK = """\
description: the benchmark's partitioned vRTHS, its protocol keys, sensors, chirp and sine records, references
defaults:
  sample_rate_hz: 2048
  substeps: 2
  plant: {model: silva2020}
studies:
  - study: ident
    kind: identify
    identification:
      signal: {type: chirp, f0_hz: 0.1, f1_hz: 20.0, amplitude_m: 0.005, duration_s: 4}
      input: held
      orders: [1, 2, 3]
      delay_test: {frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 2}
      error_model: {nominal_order: 3, q: 4, P0: 1.0, R: 1e-4}
      kfadc: {q: 4, spacing: 4}
  - study: bench
    seed: 2020
    plant:
      model: silva2020
      capacity: {force_n: 8900, stroke_m: 0.05, velocity_m_s: 1.0}
    sensors:
      - {type: band_limited_noise, displacement_power: 6.25e-14, force_power: 1.16e-3, streams: shared}
      - {type: converter, saturation: 3.8, quantum: 3.814697265625e-06, desired: true, measured: false, command: true}
    indicators: {profile: silva2020, max_lag_ms: 11.962890625, floor1: measured}
    vrths:
      structure: {benchmark_case: 1}
      partition: {type: silva2020, specimen: drawn, force_delay_ticks: 1}
      protocol: published
      integrator: zoh
      records:
        el_centro: {builtin: el_centro}
        chirp: {type: chirp, f0_hz: 0.1, f1_hz: 40, duration_s: 2, target_time_s: 2, amplitude_m_s2: 1.0}
        sine: {type: sine, frequency_hz: 2, amplitude_m_s2: 1.0, duration_s: 1}
      scaling: {factor: [0.4]}
      duration_s: 1.0
    sweep:
      vrths.structure.benchmark_case: [1, 2]
      zip:
        indicators.profile: [silva2020, seed]
        indicators.max_lag_ms: [11.962890625, 50]
      controllers.proposed.kp: {start: 1.0, stop: 2.0, step: 0.5}
    perturb:
      samples: 2
      include_nominal: true
      params:
        plant.silva2020.b1: {dist: normal, mean: 425, std: 3.3}
        plant.silva2020.k_e: {dist: normal, mean: 1.19e6, std: 5.0e4}
    controllers:
      lead_pi: {}
      pe: {order: 3, delay_ms: {from: "study:ident"}}
      kf_adc: {q: 4, spacing: 4, theta0: {from: "study:ident"}}
      proposed: {nominal: {from: "study:ident", order: 3}, spacing: 4, kp: 2.0, ki: 1.0, q: 4}
      ats: {}
  - study: rths_protocol
    sensors:
      - {type: band_limited_noise, displacement_power: 6.25e-14, force_power: 1.16e-3}
    vrths:
      structure: {benchmark_case: 2}
      partition: {type: silva2020, specimen: nominal, force_delay_ticks: 0, k_e: 1.2e6}
      protocol: rths
      records: {sine: {type: sine, frequency_hz: 1, amplitude_m_s2: 0.5, duration_s: 1}}
      scaling: {pga_g: [0.1]}
      pad_s: 0.5
    indicators: {floor1: substructure}
    controllers:
      lead_pi: {kp: 1.5}
      aem_ac: {nominal: {from: "study:ident", order: 2}, x0: {from: "study:ident", estimator: ls}, q: 4}
"""

BLOCKS = """\
study: blocks
description: a user block beside the built-in controllers and sensors
sample_rate_hz: 1024
signals:
  chirp: {type: chirp, f0_hz: 0.1, f1_hz: 5.0, amplitude_m: 0.005, duration_s: 1}
  sine: {type: sine, frequency_hz: 1, amplitude_m: 0.004, duration_s: 1, ramp_s: 0.2}
controllers:
  im: {nominal: {paper_table4: 2}}
  lead: {block: blocks/phase_lead_pi.py:PhaseLeadPI, lead_ms: 20, alpha: 0.05, kp: 2.0, ki: 5.0}
sensors:
  - {type: converter, saturation: 3.8, quantum: 3.814697265625e-06}
  - {type: band_limited_noise, displacement_power: 1.0e-14, force_power: 1.0e-3, enabled: false}
sweep:
  controllers.lead.kp: [1.0, 2.0]
  zip:
    controllers.lead.lead_ms: [15, 25]
    controllers.lead.alpha: [0.05, 0.1]
"""

SEEDS = {"features.yaml": FEATURES, "multi.yaml": MULTI, "from_folder.yaml": FROM_FOLDER,
         "benchmark.yaml": BENCHMARK, "blocks.yaml": BLOCKS}


def write_data(folder: Path):
    """The seeds' files: a CSV signal, a CSV record, a user block, an identification result."""
    data = folder / "data"
    data.mkdir(parents=True, exist_ok=True)
    (data / "tri.csv").write_text("time_s,disp_m\n" + "".join(f"{k / 100},{0.004 * math.sin(k / 10)}\n"
                                                              for k in range(101)))
    (data / "rec.csv").write_text("time_s,accel_m_s2\n" + "".join(f"{k / 100},{math.sin(k / 5)}\n"
                                                                  for k in range(201)))
    (folder / "blocks").mkdir(exist_ok=True)
    (folder / "blocks" / "phase_lead_pi.py").write_bytes((DOC_EXAMPLES / "phase_lead_pi.py").read_bytes())
    write_identification(folder / "ident_out" / "ident")


def write_identification(folder: Path):
    """An identification result as ``rths identify`` writes it (the files ``{from: ...}`` reads):
    Table 4's models as orders 1-4, x0, theta0 and the PE delay."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from rths.identification.results import MODELS_FILE, SUMMARY_FILE
    from rths.nominal import PAPER_TABLE4

    folder.mkdir(parents=True, exist_ok=True)
    orders = sorted(PAPER_TABLE4)
    pq.write_table(pa.table({
        "order": pa.array(orders, pa.int64()),
        "numerator": pa.array([list(PAPER_TABLE4[n][0]) for n in orders], pa.list_(pa.float64())),
        "denominator": pa.array([list(PAPER_TABLE4[n][1]) for n in orders], pa.list_(pa.float64())),
        "status": pa.array(["ok"] * len(orders), pa.string()),
        "message": pa.array([""] * len(orders), pa.string()),
    }), folder / MODELS_FILE)
    (folder / SUMMARY_FILE).write_text(json.dumps({"x0_kf": [0.0, 0.1, 0.0, 0.0], "x0_ls": [0.0, 0.05, 0.0, 0.0],
                                                   "kfadc_theta0": [1.0, 0.5, 0.25, 0.1], "pe_delay_ms": 12.5}))


def build_corpus(folder: Path) -> dict:
    """``{name: bytes}`` of every seed (the bundled examples under ``shipped/``), written to ``folder``
    with the files they read; each seed loads as it is."""
    from rths.bundled import example_names, examples_dir

    folder = Path(folder)
    write_data(folder)
    for name, text in SEEDS.items():
        (folder / name).write_text(text)
    shipped = sorted(examples_dir().rglob("*.yaml"))
    assert len(shipped) == len(example_names()) >= 9
    for cfg in shipped:
        target = folder / "shipped" / cfg.relative_to(examples_dir())
        target.parent.mkdir(parents=True, exist_ok=True)
        # a few perturbation / sensitivity samples: the same syntax, far fewer runs per load
        target.write_bytes(re.sub(rb"(\n\s*samples: )(\d{2,}|[3-9])\b", rb"\g<1>2", cfg.read_bytes()))
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*.yaml"))}


# ----------------------------------------------------------------------------------------------
# mutation

NUMBERS = [0, 1, -1, 2, 3, 0.5, -0.5, 1e-9, 4096, 1e5, 1e6, 1e30, -1e30, 1e300, 1e308, -1e308,
           1.7976931348623157e308, 3.8e-106, 5e-324, 1e-300, 10**30, -10**30, 2**63, 2**64, 10**400]
EXTREMES = [1e308, -1e308, 1e30, 3.8e-106, 5e-324, -5e-324, 10**30, 2**63, 1e-300, 0, 0.0]
TEXTS = ["", "x", "none", "im", "proposed", "aem_ac", "lead_pi", "sine", "chirp", "csv", "file", "synthetic",
         "silva2020", "silva202", "seed", "published", "rths", "drawn", "nominal", "shared", "independent",
         "measured", "substructure", "study:ident", "study:nope", "study:bench", "data", "data/", "data/rec.csv",
         "data/tri.csv", "blocks", ".", "..", "/", "/nonexistent", "paper_3story", "paper_eq24",
         "controllers.proposed.kp", "sensors.0.enabled", "j2_nrms_pct", "el_centro", "x" * 300, "é", "a b",
         "-", "1e-3", "yes", "ident_out/ident", "blocks/phase_lead_pi.py:PhaseLeadPI", "cdm", "zoh"]
SHAPES = [[], {}, None, True, False, ["a", "b"], [1, 2], [[1]], [1e308, 1e308], {"a": 1}, {"from": "study:ident"},
          {"from": "study:nope"}, {"from": "data", "selected": "kp"}, {"from": "ident_out/ident"},
          {"type": "csv", "path": "data"}, {"type": "csv", "path": "blocks"},
          {"type": "synthetic", "seed": 1, "duration_s": 3.8e-106}, {"type": "synthetic", "seed": 1, "dt": 3.8e-106},
          {"type": "chirp", "f0_hz": 0, "f1_hz": 1e5, "duration_s": 5000},
          {"type": "sine", "frequency_hz": 1e308, "amplitude_m_s2": 1, "duration_s": 1},
          {"start": 0, "stop": 1e308, "step": 1e306}, {"start": 0, "stop": 1, "step": 1e-9},
          {"start": 1e308, "stop": -1e308, "step": -1e308}, {"builtin": "kobe"}, {"block": "nope.py:X"},
          {"block": "blocks/phase_lead_pi.py:Nope"}, {"paper_table4": 5}, {"benchmark_case": 9},
          {"type": "silva2020", "specimen": "drawn", "force_delay_ticks": 10**30}]


def _get(node, path):
    for p in path:
        node = node[p]
    return node


def _typo(rng, word):
    word = str(word)
    if not word:
        return "x"
    i = rng.randrange(len(word))
    op = rng.randrange(4)
    if op == 0:
        return word[:i] + word[i + 1:] or "y"
    if op == 1:
        return word[:i] + rng.choice("abcdeilmnorstu_") + word[i:]
    if op == 2 and len(word) > 1:
        j = min(i + 1, len(word) - 1)
        return word[:i] + word[j] + word[i] + word[j + 1:]
    return word.upper() if word != word.upper() else word + "s"


def _value(rng, doc, old=None):
    """A replacement value: a tricky number, text or shape, a scaled or retyped old value, or a
    value from elsewhere in the document."""
    r = rng.random()
    if isinstance(old, (int, float)) and not isinstance(old, bool) and r < 0.6:
        op = rng.randrange(9)
        if op >= 6:  # the far ends of float64 and of integers
            return rng.choice(EXTREMES)
        if op == 0:
            try:
                return float(old) * 10.0 ** rng.randint(-300, 300)
            except OverflowError:
                return 1e308
        if op == 1:
            return -old
        if op == 2:
            return int(old) * 10 ** rng.randint(1, 40) if not isinstance(old, float) or math.isfinite(old) else 10**30
        if op == 3:
            return old + 1 if isinstance(old, int) else old + 0.5
        if op == 4:
            return str(old)
        return [old, old]
    if isinstance(old, str) and r < 0.35:
        return rng.choice([_typo(rng, old), [old, old], old + "/x", 1e308, {"x": old}])
    if r < 0.55:
        return rng.choice(NUMBERS)
    if r < 0.7:
        return rng.choice(TEXTS)
    if r < 0.85:
        return json.loads(json.dumps(rng.choice(SHAPES)))
    paths = [p for p in key_paths(doc) if p]
    return json.loads(json.dumps(_get(doc, rng.choice(paths)))) if paths else None


KEYS = ["type", "path", "from", "q", "kp", "ki", "zip", "study", "studies", "sweep", "start", "stop", "step",
        "duration_s", "dt", "seed", "samples", "params", "block", "enabled", "streams", "partition", "protocol",
        "specimen", "force_delay_ticks", "capacity", "floor1", "records", "scaling", "sensors", "selected",
        "order", "estimator", "include_nominal", "f0_hz", "f1_hz", "target_time_s", "kind", "defaults"]


_SCHEMA = []


def _schema_keys(parent):
    """Keys of the config's schema that could sit beside ``parent``'s keys and are missing from it:
    the properties of the smallest schema object that has all of ``parent``'s keys."""
    if not _SCHEMA:
        schema = json.loads((ROOT / "rths" / "examples" / "schema.json").read_text())
        _SCHEMA.extend(set(d["properties"]) for d in schema["definitions"].values() if d.get("properties"))
    keys = {k for k in parent if isinstance(k, str)}
    fits = sorted((props for props in _SCHEMA if keys <= props), key=len)
    return sorted(fits[0] - keys) if fits and keys else []


def mutate_point(rng, doc):
    """One value of the document, or one key its schema allows beside the keys of a mapping, set to
    an extreme number, a tricky text or shape (in place)."""
    paths = [p for p in key_paths(doc) if p]
    if not paths:
        return doc
    path = rng.choice(paths)
    node = _get(doc, path)
    extreme = rng.choice([rng.choice(EXTREMES), rng.choice(EXTREMES), rng.choice(TEXTS), rng.choice(SHAPES)])
    if isinstance(node, dict) and rng.random() < 0.7:
        missing = _schema_keys(node)
        if missing:
            node[rng.choice(missing)] = json.loads(json.dumps(extreme))
            return doc
    _get(doc, path[:-1])[path[-1]] = json.loads(json.dumps(extreme))
    return doc


def mutate_data(rng, doc):
    """Change the parsed document's values or structure in place (1-3 edits); returns it (or a new root)."""
    for _ in range(rng.choice([1, 1, 2, 3])):
        paths = list(key_paths(doc))
        leaves = [p for p in paths if p and not isinstance(_get(doc, p), (dict, list))]
        maps = [p for p in paths if p and isinstance(_get(doc, p), dict)]
        r = rng.random()
        path = rng.choice(leaves if leaves and r < 0.5 else maps if maps and r < 0.7 else paths)
        op = rng.choice(["replace", "replace", "replace", "delete", "add", "add", "rename", "move", "wrap", "dup"])
        if not path:
            if op == "replace":
                doc = _value(rng, doc)
            continue
        parent, last = _get(doc, path[:-1]), path[-1]
        old = parent[last]
        if op == "replace":
            parent[last] = _value(rng, doc, old)
        elif op == "delete":
            del parent[last]
        elif op == "add":
            if isinstance(parent, dict):
                siblings = [k for k in parent if isinstance(k, str)]
                missing = _schema_keys(old) if isinstance(old, dict) else []
                if isinstance(old, dict) and missing and rng.random() < 0.7:  # a key the schema has, left out
                    old[rng.choice(missing)] = _value(rng, doc, rng.choice([1.0, 1, "x"]))
                else:
                    key = _typo(rng, rng.choice(siblings)) if siblings and rng.random() < 0.5 else rng.choice(KEYS)
                    parent[key] = _value(rng, doc)
            else:
                parent.insert(last, _value(rng, doc))
        elif op == "rename" and isinstance(parent, dict):
            key = _typo(rng, last) if rng.random() < 0.6 else rng.choice(KEYS)
            parent[key] = parent.pop(last)
        elif op == "move":
            others = [p for p in paths if p and p[:len(path)] != path]
            if others:
                dest = rng.choice(others)
                _get(doc, dest[:-1])[dest[-1]] = json.loads(json.dumps(old))
        elif op == "wrap":
            parent[last] = rng.choice([[old], {"x": old}, {"from": old}, [old, old]])
        elif op == "dup" and isinstance(parent, list):
            parent.insert(last, json.loads(json.dumps(old)))
        if not isinstance(doc, (dict, list)):
            break
    return doc


SPECIAL = [".nan", ".inf", "-.inf", "-1", "0", "1e999", "-1e999", "1e-320", "1e308", "1e30", "3.8e-106", "[]", "{}",
           "null", "~", "&a x", "*a", "*nope", "!!binary aGk=", "!!set {a}", "!foo x", "!!python/object:os.system x",
           "<<: *a", "2024-01-01", "99999999999999999999999999", "0x10", "1_000", "'", '"', "\t", "\x00", "\x07",
           "\ufeff", "é", "{start: 0, stop: 1e308, step: 1e300}", "{start: 0, stop: 1, step: 1e-9}", "[[[[[[[[[[",
           "? [a]\n: b", "--- \n", "... ", "%YAML 1.1\n", "- ", ": ", "| \n  x", "> ", "# ", "yes", "on", "1e-3",
           "true", "study:nope", "{from: study:nope}", "{from: /nonexistent}", "{from: data, selected: kp}",
           "[a, b]", "{type: csv, path: data}", "x" * 300]


def mutate_text(rng, data: bytes) -> bytes:
    data = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.choice(["delete", "insert", "special", "special", "line_dup", "line_swap", "byte", "indent"])
        i = rng.randint(0, len(data))
        if op == "delete":
            del data[i:i + rng.randint(1, 40)]
        elif op == "insert":
            data[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == "special":
            j = min(len(data), i + rng.randint(0, 12))
            data[i:j] = rng.choice(SPECIAL).encode("utf-8", "surrogatepass")
        elif op == "byte" and data:
            data[min(i, len(data) - 1)] = rng.randrange(256)
        else:
            lines = bytes(data).split(b"\n")
            a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
            if op == "line_dup":
                lines.insert(b, lines[a])
            elif op == "line_swap":
                lines[a], lines[b] = lines[b], lines[a]
            else:
                lines[a] = b"  " + lines[a] if rng.random() < 0.5 else lines[a][2:]
            data = bytearray(b"\n".join(lines))
    return bytes(data)


def _flow(value) -> str:
    """A value as one line of YAML (a ``--set`` value)."""
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if value != value else (".inf" if value > 0 else "-.inf")
    return json.dumps(value, ensure_ascii=False)


def _study_keys(doc):
    """[(study name or None, its document)] of a parsed seed."""
    if isinstance(doc, dict) and isinstance(doc.get("studies"), list):
        return [(s.get("study") if isinstance(s, dict) else None, s) for s in doc["studies"] if isinstance(s, dict)]
    return [(None, doc)] if isinstance(doc, dict) else []


def overrides(rng, doc):
    """``(sets, cuts, studies)``: command-line items made from the document's own keys."""
    studies = _study_keys(doc)
    sets, cuts, chosen = [], [], []
    if not studies:
        return [rng.choice(["a=1", "=", "x"])], [], []
    for _ in range(rng.choice([0, 1, 1, 2, 3])):
        name, st = rng.choice(studies)
        paths = [p for p in key_paths(st) if p]
        if not paths:
            continue
        path = rng.choice(paths)
        if rng.random() < 0.3:  # a list element further on (a valid or an out-of-range index)
            lists = [p for p in paths if isinstance(_get(st, p), list)]
            if lists:
                base = rng.choice(lists)
                path = base + (rng.choice([0, 1, 2, 5, len(_get(st, base))]),) + \
                    ((rng.choice(["enabled", "streams", "saturation", "x"]),) if rng.random() < 0.6 else ())
        key = ".".join(map(str, path))
        if rng.random() < 0.2:
            key = _typo(rng, key)
        scope = f"{name}." if name and isinstance(name, str) and rng.random() < 0.5 else ""
        try:
            old = _get(st, path)
        except (KeyError, IndexError, TypeError):
            old = None
        if rng.random() < 0.3:
            sets.append(f"{scope}sweep.{key}={_flow([old, _value(rng, st, old)])}")
        else:
            sets.append(f"{scope}{key}={_flow(_value(rng, st, old))}")
    if rng.random() < 0.3:
        name, st = rng.choice(studies)
        maps = [p for p in key_paths(st) if p and isinstance(_get(st, p), dict) and _get(st, p)]
        if maps:
            path = rng.choice(maps)
            names = [str(k) for k in _get(st, path)]
            keep = rng.sample(names, rng.randint(1, len(names)))
            if rng.random() < 0.2:
                keep[0] = _typo(rng, keep[0])
            scope = f"{name}." if name and isinstance(name, str) and rng.random() < 0.5 else ""
            cuts.append(f"{scope}{'.'.join(map(str, path))}={','.join(keep)}")
    if len(studies) > 1 and rng.random() < 0.3:
        names = [n for n, _ in studies if isinstance(n, str)]
        if names:
            chosen = [rng.choice(names)] if rng.random() < 0.8 else [_typo(rng, rng.choice(names))]
    return sets, cuts, chosen


@dataclass
class Mutant:
    name: str
    data: bytes
    sets: list = field(default_factory=list)
    cuts: list = field(default_factory=list)
    studies: list = field(default_factory=list)
    how: str = ""

    def command(self, folder="DIR"):
        """The ``rths validate`` command line that loads this mutant."""
        import shlex

        args = ["rths", "validate", f"{folder}/{self.name}"]
        for flag, items in (("--set", self.sets), ("--only", self.cuts), ("--study", self.studies)):
            for item in items:
                args += [flag, item]
        return shlex.join(args)


def dump(doc) -> bytes:
    """A parsed document as YAML again (what a value or structure mutant is written as)."""
    return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False, width=10**6).encode()


def seed_as_written(mutant, corpus) -> bytes:
    """The seed of ``mutant`` as its mutation wrote the unchanged parts (dumped again when its values
    or structure were changed): the base a diff shows only the mutation against."""
    text = corpus[mutant.name]
    return dump(yaml.safe_load(text.decode())) if mutant.how in ("point", "data", "data+set") else text


def mutate(rng, corpus: dict) -> Mutant:
    """One mutant of a seed of ``corpus`` (``{name: bytes}``): values and structure (parsed and
    dumped again), bytes, or command-line items, or several of these."""
    name = rng.choice(sorted(corpus))
    text = corpus[name]
    kind = rng.choice(["point", "point", "point", "data", "data", "text", "set", "set", "data+set"])
    doc = yaml.safe_load(text.decode())
    sets, cuts, studies = [], [], []
    if kind == "point":
        doc = mutate_point(rng, doc)
        text = dump(doc)
    if "data" in kind:
        doc = mutate_data(rng, doc)
        text = dump(doc)
    if kind == "text":
        text = mutate_text(rng, text)
    if "set" in kind:
        sets, cuts, studies = overrides(rng, doc)
    return Mutant(name, text, sets, cuts, studies, kind)


# ----------------------------------------------------------------------------------------------
# checking

@dataclass
class Outcome:
    kind: str  # loaded, refused, raw, catch-all, unplaced, slow
    site: str = ""
    detail: str = ""
    elapsed: float = 0.0

    @property
    def defect(self):
        return self.kind not in ("loaded", "refused")


def exception_site(exc) -> str:
    """``rths/FILE.py:LINE in FUNCTION: TYPE``: the innermost frame of rths's own code."""
    package = str(ROOT / "rths")
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename.startswith(package)]
    frame = frames[-1] if frames else traceback.extract_tb(exc.__traceback__)[-1]
    where = Path(frame.filename).resolve()
    try:
        where = where.relative_to(ROOT)
    except ValueError:
        pass
    return f"{where.as_posix()}:{frame.lineno} in {frame.name}: {type(exc).__name__}"


def check(folder: Path, mutant: Mutant, time_bound_s: float = 20.0) -> Outcome:
    """Load ``mutant`` from ``folder`` as ``rths validate`` does (each study listed) and sort the outcome."""
    from rths.cli import _validate_one
    from rths.errors import ConfigError, RthsError
    from rths.study import load_studies
    from rths.study.locations import INTERNAL_ERROR

    target = Path(folder) / mutant.name
    target.write_bytes(mutant.data)
    named = (str(target), "--set", "--only", "--study")
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            loaded = load_studies(target, list(mutant.sets), out_dir=Path(folder) / "out", cuts=list(mutant.cuts),
                                  studies=list(mutant.studies) or None, verb="validating")
            for study in loaded:
                _validate_one(target, study)
        out = Outcome("loaded")
    except ConfigError as exc:
        inner = [f"{loc}: {msg}" for loc, msg in exc.issues if INTERNAL_ERROR in msg]
        unplaced = [f"{loc}: {msg}" for loc, msg in exc.issues if not any(n in loc for n in named)]
        if inner:
            out = Outcome("catch-all", inner[0].split(" (")[-1][:120], inner[0])
        elif unplaced or not exc.issues:
            out = Outcome("unplaced", "issue names no file", (unplaced or ["no issues"])[0])
        else:
            out = Outcome("refused")
    except RthsError as exc:
        text = str(exc)
        out = Outcome("refused") if any(n in text for n in named) else Outcome("unplaced", type(exc).__name__, text)
    except Exception as exc:  # noqa: BLE001 - what the fuzz looks for
        out = Outcome("raw", exception_site(exc), "".join(traceback.format_exception(exc)))
    out.elapsed = time.perf_counter() - t0
    if not out.defect and out.elapsed > time_bound_s:
        out = Outcome("slow", f"more than {time_bound_s:g} s", f"{out.elapsed:.1f} s", out.elapsed)
    return out


def run(folder: Path, corpus: dict, n: int, seed: int = 0, report=None):
    """Check ``n`` mutants (seeded); returns ``(counts by kind, {site: (count, first mutant, outcome)})``."""
    rng = random.Random(seed)
    counts, sites = {}, {}
    for i in range(n):
        mutant = mutate(rng, corpus)
        out = check(folder, mutant)
        counts[out.kind] = counts.get(out.kind, 0) + 1
        if out.defect:
            key = f"{out.kind}: {out.site}"
            count, first, first_out = sites.get(key, (0, mutant, out))
            sites[key] = (count + 1, first, first_out)
        if report is not None:
            report(i + 1, counts)
    return counts, sites
