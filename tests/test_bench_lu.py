# scripts/bench/bench_lu.py: both LU packages solve the same Newton matrix to round-off, and
# MUMPS without scaling solves the satellite's (multipliers) as with it.
from __future__ import annotations

import csv

from conftest import run_script


def test_quick_run_solves_each_matrix_with_both_packages(tmp_path):
    run_script("bench/bench_lu", "--quick", "--out", str(tmp_path))
    rows = list(csv.DictReader(open(tmp_path / "bench_lu.csv")))
    sizes = sorted({int(r["unknowns"]) for r in rows})
    assert sizes == [120, 324, 1020]
    for n in sizes:
        got = {r["package"]: r for r in rows if int(r["unknowns"]) == n}
        assert set(got) == {"mumps", "petsc"}
        for r in got.values():
            # a backward-stable LU: ||A x - b|| / ||b|| a modest multiple of eps cond(A)
            assert float(r["residual"]) < 1e-10
            assert float(r["factor_ms"]) > 0.0 and float(r["solve_ms"]) > 0.0


def test_quick_run_compares_mumps_scalings_on_the_satellite(tmp_path):
    run_script("bench/bench_lu", "--quick", "--out", str(tmp_path))
    rows = list(csv.DictReader(open(tmp_path / "bench_lu_scaling.csv")))
    assert [int(r["unknowns"]) for r in rows] == [348, 984]
    for r in rows:
        for s in ("77", "0"):
            assert float(r[f"residual_{s}"]) < 1e-8
            assert float(r[f"factor_ms_{s}"]) > 0.0
        # the two factorizations' solutions agree to a few eps of the largest component
        assert float(r["solution_difference"]) < 1e-12
