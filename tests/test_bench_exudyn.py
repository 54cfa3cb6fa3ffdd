"""scripts/bench/bench_exudyn.py --quick (only where the optional package exudyn is installed)."""
import csv

import pytest

from conftest import run_script

pytest.importorskip("exudyn", reason="optional: pip install -e .[bench]")


@pytest.mark.slow
@pytest.mark.serial
def test_quick_run_writes_both_codes_for_every_case(tmp_path):
    run_script("bench/bench_exudyn", "--quick", "--no-jit", "--out", str(tmp_path))
    assert (tmp_path / "bench_exudyn.png").stat().st_size > 0
    with open(tmp_path / "bench_exudyn.csv") as f:
        rows = list(csv.DictReader(f))
    for case in ("static", "vibration-linear", "vibration-nonlinear"):
        codes = {r["code"] for r in rows if r["case"] == case}
        assert {"ours", "exudyn"} <= codes, case
    static = {r["code"]: float(r["error"]) for r in rows
              if r["case"] == "static" and r["nx"] == "8"}
    # 8 x 2 elements: both within 1e-3 of the elastica tip (measured 3.7e-4 and 1.6e-4)
    assert static["ours"] < 1e-3
    assert static["exudyn"] < 1e-3
    # 4 x 1: the full rule locks (8.1e-3), the reduced one is nearer the elastica than
    # Exudyn's reduced-integration element (measured 1.4e-4 against 4.7e-4)
    coarse = {r["code"]: float(r["error"]) for r in rows
              if r["case"] == "static" and r["nx"] == "4"}
    assert coarse["ours-reduced"] < coarse["exudyn"] < coarse["ours"]
    assert {r["code"] for r in rows if r["case"] == "vibration-nonlinear"} >= {"ours-reduced"}


@pytest.mark.slow
@pytest.mark.serial
def test_quick_maneuver_agrees_between_the_codes(tmp_path):
    """scripts/bench/bench_exudyn_maneuver.py --quick: both plates, driven through the first
    10 s of Eq. (54), stay within 1 % of max |w_P| of our 16 x 2 reference (measured 3.6e-3
    to 4.4e-3 ours, 0.7e-3 to 1.8e-3 Exudyn, on 8 x 1): the same scene in both codes."""
    run_script("bench/bench_exudyn_maneuver", "--quick", "--out", str(tmp_path))
    assert (tmp_path / "bench_exudyn_maneuver.png").stat().st_size > 0
    with open(tmp_path / "bench_exudyn_maneuver.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["code"] for r in rows} == {"ours", "ours-reduced", "exudyn"}
    assert all(r["status"] == "completed" and float(r["error"]) < 1e-2 for r in rows), rows
