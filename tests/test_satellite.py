"""The satellite examples of Sec. 7.1: thermally induced vibration, maneuver, MPI agreement."""
import json

import meshio
import numpy as np
import pytest

from conftest import run_script
from rftc_fem.analysis import amplitude_growth


def _growth(out, skip):
    d = np.genfromtxt(out / "probes.csv", delimiter=",", names=True, deletechars="")
    rate, amp, _, period = amplitude_growth(d["t"], d["P.w"], skip=skip)
    return rate, amp, period


@pytest.fixture(scope="module")
def flutter(tmp_path_factory):
    """RFTC and RFCT on a coarse array, 45 s (about 10 periods of the first mode)."""
    out = {}
    for model in ("rftc", "rfct"):
        d = tmp_path_factory.mktemp(model)
        run_script("satellite_array", "--model", model, "--nx", "8", "--ny", "1", "--dt", "0.1",
                   "--t-end", "45", "--no-progress", "--write-every", "1000", "--out", str(d))
        out[model] = d
    return out


# Fig. 13: with the incidence following the deformed normal (RFTC) the vibration amplitude
# grows; with constant incidence (RFCT) it stays constant. The full-size run (16x2, 100 s)
# measured +2.0e-3 1/s (RFTC) and -3.7e-5 1/s (RFCT), docs/examples.md.
def test_rftc_amplitude_grows(flutter):
    rate, amp, period = _growth(flutter["rftc"], skip=5.0)
    assert len(amp) >= 6
    assert rate > 5e-4, (rate, amp)


def test_rfct_amplitude_constant(flutter):
    rate_c, amp, _ = _growth(flutter["rfct"], skip=5.0)
    rate_t, _, _ = _growth(flutter["rftc"], skip=5.0)
    assert abs(rate_c) < 0.1 * rate_t, (rate_c, rate_t)


def test_constraint_held_along_the_runs(flutter):
    for d in flutter.values():
        s = json.loads((d / "summary.json").read_text())
        assert s["status"] == "completed"
        assert s["max_constraint_residual"] < 1e-8


def test_maneuver_follows_prescribed_rate(tmp_path):
    run_script("maneuver", "--quick", "--no-progress", "--out", str(tmp_path))
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "completed"
    # generalized-alpha velocity of a prescribed coordinate: O(dt^2) error of the rate
    assert s["omega_y_max_error"] < 1e-3 * np.pi / 50
    assert s["max_constraint_residual"] < 1e-8
    for png in ("omega_y.png", "deflection_temperature.png", "phase.png"):
        assert (tmp_path / png).stat().st_size > 1000


def test_reduced_membrane_rule_lifts_the_locking_of_the_quick_maneuver(tmp_path):
    """The quick maneuver (t_b = 16 s: the hub spins up in 2 s, max |w_P| = 0.53 m) on its
    8 x 1 array with --membrane full and reduced, against the full rule on 32 x 4 cells (same
    steps, so the time error cancels). Measured: full 9.8e-3, reduced 8.6e-4 of max |w_P|
    (the reduced rule on 32 x 4 is 6.5e-5 from the reference)."""
    P = {}
    for name, args in (("full", ()), ("reduced", ()), ("reference", ("--nx", "32", "--ny", "4"))):
        rule = "reduced" if name == "reduced" else "full"
        run_script("maneuver", "--quick", "--no-progress", "--model", "rfc", "--membrane", rule,
                   *args, "--out", str(tmp_path / name))
        s = json.loads((tmp_path / name / "summary.json").read_text())
        assert s["status"] == "completed" and s["membrane"] == rule
        assert s["max_constraint_residual"] < 1e-8
        P[name] = np.genfromtxt(tmp_path / name / "probes.csv", delimiter=",", names=True,
                                deletechars="")["P.w"]
    scale = np.abs(P["reference"]).max()
    err = {k: np.abs(P[k] - P["reference"]).max() / scale for k in ("full", "reduced")}
    assert err["reduced"] < 2e-3 < err["full"], err
    assert err["reduced"] < err["full"] / 4.0, err


def test_maneuver_releases_the_hub_after_t_b(tmp_path):
    """--after-t-b release (the paper's, the default) against hold: the same run up to t_b
    (quick: 16 s); after it the released hub turns with the array's vibration, the held one
    stays at rest, and the rate is checked against Eq. (54) only while it is prescribed."""
    runs = {}
    for mode in ("release", "hold"):
        run_script("maneuver", "--quick", "--no-progress", "--t-end", "20", "--after-t-b", mode,
                   "--out", str(tmp_path / mode))
        runs[mode] = np.genfromtxt(tmp_path / mode / "probes.csv", delimiter=",", names=True,
                                   deletechars="")
        s = json.loads((tmp_path / mode / "summary.json").read_text())
        assert s["status"] == "completed" and s["omega_y_max_error"] < 1e-3 * np.pi / 50
    r, h = runs["release"], runs["hold"]
    before, after = r["t"] <= 16.0 + 1e-9, r["t"] > 16.0 + 1e-9
    assert np.abs(r["hub.wy"][before] - h["hub.wy"][before]).max() == 0.0
    assert np.abs(r["P.w"][before] - h["P.w"][before]).max() == 0.0
    # held at rest: the generalized-alpha rate of a prescribed coordinate, O(dt^2) as above
    assert np.abs(h["hub.wy"][after]).max() < 1e-3 * np.pi / 50
    assert np.abs(r["hub.wy"][after]).max() > 0.1 * np.pi / 50


@pytest.mark.mpi
def test_satellite_serial_and_two_ranks_agree(tmp_path):
    args = ["--quick", "--no-progress"]
    run_script("satellite_array", *args, "--out", str(tmp_path / "s"))
    run_script("satellite_array", *args, "--out", str(tmp_path / "p"), ranks=2)
    s, p = (np.genfromtxt(tmp_path / d / "probes.csv", delimiter=",", names=True,
                          deletechars="") for d in ("s", "p"))
    assert len(s) == len(p) > 10
    for name in s.dtype.names:
        if name == "clamp.residual":
            continue
        scale = max(np.abs(s[name]).max(), 1e-30)
        if name in ("P.u", "P.v", "P.w"):  # differences of positions ~9 m (Eq. 53)
            scale = max(scale, 9.0)
        assert np.abs(s[name] - p[name]).max() <= 1e-8 * scale, name


# The hub's shadow on the array (--shadow on): rays toward the sun, -s = (-sin a0, 0, cos a0),
# leave an array point (x, y, 0) and meet the hub's face x = 1 at height (x - 1)/tan(a0): the
# point is dark while that height is below the hub's top z = 1, i.e. for x < x_s = 1 + tan(a0).
# c_s of a node is the lit share of its footprint [x - dx/2, x + dx/2] (flat array at t = 0).
def test_hub_shadow_on_the_array_matches_the_geometry(tmp_path):
    a0 = 65.0
    run_script("satellite_array", "--quick", "--no-progress", "--shadow", "on", "--t-end", "0.1",
               "--dt", "0.05", "--solar-angle", str(a0), "--out", str(tmp_path))
    with meshio.xdmf.TimeSeriesReader(tmp_path / "fields.xdmf") as reader:
        points, _ = reader.read_points_cells()
        t, nodal, _ = reader.read_data(0)
    assert t == 0.0
    x_s = 1.0 + np.tan(np.deg2rad(a0))
    dx = 1.0                                  # quick mesh: 8 cells on 8 m
    x = points[:, 0]
    lo, hi = np.maximum(x - 0.5 * dx, 1.0), np.minimum(x + 0.5 * dx, 9.0)
    lit = np.clip(hi - np.maximum(lo, x_s), 0.0, None) / (hi - lo)
    assert np.abs(np.ravel(nodal["c_s"]) - lit).max() < 1e-9


# The staggered coupling (--coupling staggered: the temperatures with the last step's
# configuration, then the mechanics) lags the thermal load by one step: it differs from the
# monolithic solve by O(h), so halving the step halves the difference (first order; the
# scheme itself is second order, and that part cancels in the difference at equal h).
def test_staggered_satellite_approaches_monolithic_at_first_order(tmp_path):
    diff = {}
    for dt in ("0.05", "0.025"):
        runs = {}
        for coupling in ("monolithic", "staggered"):
            out = tmp_path / f"{coupling}_{dt}"
            run_script("satellite_array", "--nx", "8", "--ny", "1", "--t-end", "2", "--dt", dt,
                       "--coupling", coupling, "--write-every", "1000", "--no-progress",
                       "--out", str(out))
            runs[coupling] = np.genfromtxt(out / "probes.csv", delimiter=",", names=True,
                                           deletechars="")
            assert json.loads((out / "summary.json").read_text())["coupling"] \
                == coupling
        diff[dt] = {k: np.abs(runs["monolithic"][k] - runs["staggered"][k]).max()
                    for k in ("P.w", "P.T1", "hub.wy")}
    for k in ("P.w", "P.T1", "hub.wy"):
        assert diff["0.05"][k] > 0 and 1.6 < diff["0.05"][k] / diff["0.025"][k] < 2.5, k
