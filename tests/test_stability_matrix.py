"""scripts/checks/stability_matrix.py: its generalized-alpha prediction and two of its cases."""
import csv
import importlib
import sys

import numpy as np
import pytest

from conftest import SCRIPTS, run_script


@pytest.fixture(scope="module")
def sm():
    checks = str(SCRIPTS / "checks")
    sys.path.insert(0, checks)  # a module in sys.modules (its dataclasses need it)
    try:
        return importlib.import_module("stability_matrix")
    finally:
        sys.path.remove(checks)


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
    run_script("checks/stability_matrix", "--quick", "--only", case, "--out", str(tmp_path))
    with open(tmp_path / "matrix.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["case"] for r in rows] == [case]
    assert rows[0]["result"] == "PASS", rows[0]


def test_impact_resolved_by_step_limit(sm, tmp_path):
    """Plate landing at v0 = 5 cm/s on a plane with eps_N = 1e9 N/m^3 (omega_N dt = 13.6 at
    the requested dt = 1 ms): Contact.max_step() limits the steps in which points open or
    close to omega_N h <= 1, so the impacts are resolved and the penalty contact cannot gain
    energy. Bounds from the energy balance (damping only lowers them): rebound speed <= v0,
    depth <= delta with eps delta^2 / 2 = rho h (v0^2 / 2 + g delta)."""
    eps, v0 = 1e9, 0.05
    sm.plate_on_plane(tmp_path, True, eps, v0=v0, dt=1e-3, t_end=0.02)
    o = sm.Outputs(tmp_path)
    assert o.basic() is None
    w2 = eps / (sm.PLATE["rho"] * sm.PLATE["h"])
    delta = (sm.G + np.sqrt(sm.G**2 + w2 * v0**2)) / w2
    assert o.col("penetration").max() <= delta
    assert o.col("mean_vz").max() <= v0
    assert o.col("mean_vz").max() > 0.5 * v0       # it did bounce (damping e^{-25 t})
    assert o.summary["rejected_steps"] > 0         # the limiter acted
    assert np.diff(o.col("t")).min() <= 1.0 / np.sqrt(w2) * (1 + 1e-9)
