"""scripts/stability_matrix.py: its generalized-alpha prediction and two of its cases."""
import csv
import importlib
import sys

import numpy as np
import pytest

from conftest import SCRIPTS, run_script


@pytest.fixture(scope="module")
def sm():
    sys.path.insert(0, str(SCRIPTS))  # a module in sys.modules (its dataclasses need it)
    try:
        return importlib.import_module("stability_matrix")
    finally:
        sys.path.remove(str(SCRIPTS))


def test_sdof_prediction_limits(sm):
    """rho_inf = 1 is the trapezoidal rule (energy of a linear oscillator conserved at any
    omega dt); rho_inf = 0 annihilates omega dt -> infinity (its energy is gone after three steps);
    the tip-load shape's modal energy shares 12/b_i^4 sum to 1 (four modes: 1 - 6.2e-4)."""
    for w in (0.1, 1.0, 10.0, 1e3):
        assert sm.sdof_energy_ratio(1.0, w, 37) == pytest.approx(1.0, rel=1e-7)  # round-off ~ w^2 eps
    assert sm.sdof_energy_ratio(0.0, 1e6, 3) < 1e-9
    assert sum(12.0 / b**4 for b in sm.BETA_L) == pytest.approx(1.0, abs=7e-4)
    ratios = [sm.modal_energy_ratio(r, 2 * np.pi / 5, 25) for r in (0.0, 0.5, 0.8, 1.0)]
    assert all(a < b for a, b in zip(ratios, ratios[1:]))


@pytest.mark.parametrize("case", ["diverging", "eclipse"])
def test_case_passes(case, tmp_path):
    run_script("stability_matrix", "--quick", "--only", case, "--out", str(tmp_path))
    with open(tmp_path / "matrix.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case"] for r in rows] == [case]
    assert rows[0]["result"] == "PASS", rows[0]
