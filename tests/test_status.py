"""Statuses in one place (rths.status): every loop code maps to a run status and each run status
but ``error`` comes from a code, the generated loop writes the enum's codes, the kernels return
them, and the tables and run files hold the run status as a plain string."""

import enum
import json
import re

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from helpers import ROOT, invoke, write

from rths import status as S
from rths.blocks import compose
from rths.blocks.builtin import BUILTIN
from rths.blocks.compose import Composition, loop_source
from rths.status import RUN_STATUS, LoopStatus, RunStatus

# what README calls a run's statuses (the results tables' ``status`` column)
README_STATUSES = {"ok", "diverged", "error", "force_capacity", "stroke_capacity", "velocity_capacity"}


def test_every_loop_code_maps_to_a_run_status_and_back():
    assert set(RUN_STATUS) == set(LoopStatus) and set(S.REASONS) == set(LoopStatus)
    assert {s.value for s in RunStatus} == README_STATUSES
    assert all(type(s.value) is str for s in RunStatus)
    back = {s: {code for code, run in RUN_STATUS.items() if run == s} for s in RunStatus}
    assert back[RunStatus.OK] == {LoopStatus.OK} and back[RunStatus.ERROR] == set()  # error: a run that raised
    assert back[RunStatus.DIVERGED] == {LoopStatus.NONFINITE, LoopStatus.STROKE_LIMIT, LoopStatus.BOUND,
                                        LoopStatus.ERROR_LIMIT}
    for code in S.CAPACITY_CODES:  # one capacity status per capacity code, of the same name
        assert back[RUN_STATUS[code]] == {code} and RUN_STATUS[code].name == code.name
    assert all(S.REASONS[code] for code in LoopStatus if code != LoopStatus.OK) and S.REASONS[LoopStatus.OK] == ""
    # an int from a loop (numpy's or Python's) finds its member
    assert RUN_STATUS[int(np.int64(6))] is RunStatus.STROKE_CAPACITY and LoopStatus(5) is LoopStatus.FORCE_CAPACITY
    # the groups: disjoint, none of them ok, and a member equals the table's plain string
    groups = (S.CAPACITY_STATUSES, S.FAILED_STATUSES, S.DIVERGED_STATUSES)
    assert sum(len(g) for g in groups) == len(set().union(*groups)) == len(RunStatus) - 1
    assert {s.value for s in S.CAPACITY_STATUSES} == {"force_capacity", "stroke_capacity", "velocity_capacity"}
    assert "force_capacity" in S.CAPACITY_STATUSES and "error" in S.FAILED_STATUSES and "ok" == RunStatus.OK
    assert f"{RunStatus.DIVERGED}" == str(RunStatus.DIVERGED) == "diverged"


def _stopping_codes(src):
    return {int(c) for c in re.findall(r"\bstatus(?:\[m\])? = (\d+)\b", src)}


def test_the_generated_loops_status_constants_come_from_the_enum(monkeypatch):
    comp = Composition(BUILTIN["plant"]["servo_hydraulic"], BUILTIN["controller"]["proposed"],
                       [BUILTIN["sensor"]["white_noise"]])
    src = loop_source(comp)
    # every code but a structure's bound (which a substructure returns: ``ns_status``)
    assert _stopping_codes(src) == {int(c) for c in LoopStatus} - {int(LoopStatus.BOUND)}
    assert "LoopStatus" not in src and "alive[m] = status[m] == 0" in src  # plain ints in the source
    # renumber the enum: every code the source writes follows it
    shifted = enum.IntEnum("LoopStatus", {m.name: m.value + 100 for m in LoopStatus})
    monkeypatch.setattr(compose, "LoopStatus", shifted)
    moved = loop_source(comp)
    assert _stopping_codes(moved) == {c + 100 for c in _stopping_codes(src)}
    assert "alive[m] = status[m] == 100" in moved


def test_the_kernels_return_the_enums_codes():
    from rths.blocks.kernels.open_loop import run_open_loop
    from rths.plant import PlantParams, plant_consts

    fs, n_sub, N = 1024.0, 2, 64
    u = np.full(2 * n_sub * N + 1, 0.01)  # a step of 10 mm against a stroke limit of 1 mm
    status, k = run_open_loop(u, fs, n_sub, plant_consts(PlantParams()), 1e-3, np.zeros(6), np.zeros(N), np.zeros(N))
    assert status == LoopStatus.STROKE_LIMIT and 0 < k < N
    status, k = run_open_loop(u, fs, n_sub, plant_consts(PlantParams()), 1.0, np.zeros(6), np.zeros(N), np.zeros(N))
    assert status == LoopStatus.OK and k == N


def test_the_c_twins_status_codes_are_the_enums():
    # scripts/closed_loop.c (the C twin that scripts/bench.py times and compares) cannot import the
    # enum: its codes must be LoopStatus's
    src = (ROOT / "scripts" / "closed_loop.c").read_text()
    enum_line = re.search(r"enum \{ STATUS_OK[^}]*\}", src).group(0)
    codes = {name: int(v) for name, v in re.findall(r"STATUS_([A-Z_]+) = (\d+)", enum_line)}
    assert codes == {"OK": LoopStatus.OK, "NONFINITE": LoopStatus.NONFINITE, "STROKE": LoopStatus.STROKE_LIMIT,
                     "BOUND": LoopStatus.BOUND}


def test_a_result_holds_its_run_status_as_a_plain_string():
    from rths.plant import PlantParams
    from rths.simulate import simulate_tracking

    fs = 1024.0
    d = 0.005 * np.sin(2 * np.pi * 2.0 * np.arange(1024) / fs)
    ok = simulate_tracking(d, fs)
    capped = simulate_tracking(d, fs, plant=PlantParams(capacity={"stroke_m": 0.001}))
    assert (ok.status, capped.status) == ("ok", "stroke_capacity")
    assert type(ok.status) is str and type(capped.status) is str
    assert capped.reason.startswith(S.REASONS[LoopStatus.STROKE_CAPACITY] + ": ")


STUDIES = """\
studies:
  - study: mixed
    signals:
      sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 3.0}
    controllers:
      im: {}
      proposed: {kp: 2.0, ki: 1.0, integral: raw}
  - study: capped
    signals:
      sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}
    controllers:
      im: {}
    plant: {capacity: {stroke_m: 0.001}}
"""


def test_the_tables_and_run_files_hold_the_status_as_a_plain_string(tmp_path):
    cfg = write(tmp_path, STUDIES, "s.yaml")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1, res.output
    assert res.output.strip().splitlines()[-1].endswith("0 failed, 1 diverged, 1 at the actuator's capacity")
    seen = set()
    for study in ("mixed", "capped"):
        folder = tmp_path / "out" / study
        table = pq.read_table(folder / "indicators.parquet")
        assert table.schema.field("status").type == pa.string()  # written as plain strings (rths.results.tables)
        values = table.column("status").to_pylist()
        assert all(type(v) is str for v in values) and set(values) <= README_STATUSES
        seen |= set(values)
        for path in (folder / "runs").glob("*.json"):
            assert type(json.loads(path.read_text())["result"]["status"]) is str
    assert seen == {"ok", "diverged", "stroke_capacity"}
