"""Deployment scene (Sec. 7.2): drive of Eq. (55), geometry, and the script's contract."""
import json

import numpy as np
import pytest

from conftest import run_script
from rftc_fem.deployment import DRIVES, ArrayGeometry, drive


@pytest.mark.parametrize("name", list(DRIVES))
def test_drive_is_continuous_and_ends_deployed(name):
    t1, t2, t3 = DRIVES[name]
    L, s0 = 5.0, 0.3
    for tk in (t1, t2, t3):
        assert drive(tk - 1e-9, L, s0, t1, t2, t3) == pytest.approx(drive(tk, L, s0, t1, t2, t3),
                                                                      abs=1e-8)
    assert drive(0.0, L, s0, t1, t2, t3) == s0
    assert drive(200.0, L, s0, t1, t2, t3) == L
    a_d = (L - s0) / (t1 * t2)
    v = (drive(0.5 * (t1 + t2) + 1e-4, L, s0, t1, t2, t3)
         - drive(0.5 * (t1 + t2) - 1e-4, L, s0, t1, t2, t3)) / 2e-4
    assert v == pytest.approx(a_d * t1, rel=1e-8)  # v_m = a_d t1


def test_stowed_geometry_is_a_zigzag_that_deploys_to_the_span():
    g = ArrayGeometry()
    a = g.panel_length
    for k in range(g.n_panels):
        assert np.linalg.norm(g.stowed_hinge(k + 1) - g.stowed_hinge(k)) == pytest.approx(a)
    d0, d1 = g.direction(0), g.direction(1)
    assert np.degrees(np.arccos(-d0 @ d1)) == pytest.approx(2.0)  # theta_0 between panels
    assert g.deployed_hinge(g.n_panels)[0] - g.hinge_x == pytest.approx(g.length)
    assert g.s0 == pytest.approx(0.0, abs=1e-14)


def _check(out, ranks):
    s = json.loads((out / "summary.json").read_text())
    for key in ("scene", "status", "dofs", "steps", "rejected_steps", "newton_iterations",
                "wall_time_s", "mpi_ranks", "contact", "thermal", "drive"):
        assert key in s, key
    assert s["status"] == "completed"
    assert s["mpi_ranks"] == ranks
    assert s["max_hinge_residual"] < 1e-8
    assert s["max_drive_error"] < 1e-8
    assert s["max_wire_residual"] < 1e-8
    assert (out / "fields.xdmf").exists() and (out / "fields.h5").exists()
    assert (out / "fig22_temperature_gradients.png").stat().st_size > 1000
    d = np.genfromtxt(out / "probes.csv", delimiter=",", names=True, deletechars="")
    for col in ("P.x", "P.z", "P.u", "P.v", "P.w", "P.T1", "B.T1", "Q.z", "D.x", "drive.d"):
        assert col in d.dtype.names, col
    assert np.abs(d["D.x"] - 1.0 - d["drive.d"]).max() < 1e-8
    # P (h_1, bottom panel) is in the shadow: T1 stays 0 up to the solve's round-off
    # (|T1| of a lit panel is ~1e2 K/m, so 1e-12 K/m is far below any physical value)
    assert np.abs(d["P.T1"]).max() <= 1e-12
    assert d["Q.T1"][-1] > 0.0                # Q (h_3) is lit
    return d


@pytest.mark.mpi
def test_deploy_quick_serial_and_two_ranks(tmp_path):
    args = ["--quick", "--contact", "off", "--no-progress"]
    run_script("deploy_array", *args, "--out", str(tmp_path / "s"))
    run_script("deploy_array", *args, "--out", str(tmp_path / "p"), ranks=2)
    s, p = _check(tmp_path / "s", 1), _check(tmp_path / "p", 2)
    assert len(s) == len(p) > 5
    for name in ("P.z", "B.x", "Q.z", "Q.T1"):
        assert np.abs(s[name] - p[name]).max() <= 1e-8 * max(np.abs(s[name]).max(), 1.0), name


def test_deploy_quick_with_contact(tmp_path):
    """STS between adjacent panels and STRS against the satellite in the monolithic solve."""
    run_script("deploy_array", "--quick", "--contact", "on", "--no-progress",
               "--pictures", "0.5", "--out", str(tmp_path))
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["contact"] == "on"
    d = _check(tmp_path, 1)
    for col in ("sts.force", "sts.penetration", "sts.active", "strs.force", "strs.slipping"):
        assert col in d.dtype.names, col
        assert np.all(np.isfinite(d[col])), col
    assert np.all(d["sts.active"] == 0)  # the stowed faces' gaps stay positive (hinge bands out)
    xdmf = (tmp_path / "fields.xdmf").read_text()
    for k in range(2, 5):  # slaves: panels 2-4 on their neighbours, 1-2 on the satellite
        assert f"panel{k}_contact_pressure" in xdmf
    assert (tmp_path / "contact.png").stat().st_size > 1000
    assert (tmp_path / "picture_t0.5.png").stat().st_size > 5000  # Fig. 21-like view
