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
