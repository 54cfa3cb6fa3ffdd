"""Deployment scene (Sec. 7.2): drive of Eq. (55), geometry, the contact pairs, and the
script's contract."""
import json

import meshio
import numpy as np
import pytest
from mpi4py import MPI

from conftest import run_script
from forms.plate import PlateMaterial
from rftc_fem.deployment import DRIVES, ArrayGeometry, ContactSettings, deployment, drive
from rftc_fem.plate import Plate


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
    assert (out / "fields.xdmf").exists() and (out / "fields" / "mesh.h5").exists()
    with meshio.xdmf.TimeSeriesReader(out / "fields.xdmf") as reader:
        reader.read_points_cells()
        _, nodal, cells = reader.read_data(reader.num_steps - 1)
    assert np.all(np.isfinite(nodal["c_s"])) and set(cells["plate"][0]) == {1, 2, 3, 4}
    assert (out / "fig22_temperature_gradients.png").stat().st_size > 1000
    d = np.genfromtxt(out / "probes.csv", delimiter=",", names=True, deletechars="")
    for col in ("P.x", "P.z", "P.u", "P.v", "P.w", "P.T1", "B.T1", "Q.T1", "D.T1", "Q.z", "D.x",
                "drive.d"):
        assert col in d.dtype.names, col
    assert np.abs(d["D.x"] - 1.0 - d["drive.d"]).max() < 1e-8
    # stowed, panel k+1 lies over all of panel k (the same x- and y-range): every footprint
    # of panels 1-3 is covered, c_s = 0, and T1 at P, B, Q
    # (on panels 1, 2, 3) stays 0 (equal emissivities: no gradient without sunlight) but
    # for the slivers that the unfolding uncovers, at most as wide as the largest x-motion
    # dx of the stack's ends: a fraction <= dx / (h/2) of a footprint (h/2 its half-width),
    # so |T1| <= dx / (h/2) times the lit value, that of D (panel 4, the top of the stack)
    lit = np.abs(d["D.T1"]).max()
    assert lit > 100.0
    dx = max(np.ptp(d[f"{k}.x"]) for k in "PBQD")
    half = 0.5 * s["panel_length"] / s["nx"]
    for col in ("P.T1", "B.T1", "Q.T1"):
        assert np.abs(d[col]).max() <= dx / half * lit, col
    return d


@pytest.mark.mpi
@pytest.mark.parametrize("contact", ["on", "off"])
def test_deploy_quick_serial_equals_two_ranks(tmp_path, contact):
    """Every probe column, heat and shadowing on, serial = 2 ranks to round-off (1e-8);
    with contact: STS between adjacent panels and STRS against the satellite."""
    args = ["--quick", "--contact", contact, "--no-progress"]
    pictures = ["--pictures", "0.5"] if contact == "on" else []
    run_script("deploy_array", *args, *pictures, "--out", str(tmp_path / "s"))
    run_script("deploy_array", *args, "--out", str(tmp_path / "p"), ranks=2)
    s, p = _check(tmp_path / "s", 1), _check(tmp_path / "p", 2)
    assert len(s) == len(p) > 5
    assert s.dtype.names == p.dtype.names
    for name in s.dtype.names:
        assert np.abs(s[name] - p[name]).max() <= 1e-8 * max(np.abs(s[name]).max(), 1.0), name
    if contact == "on":
        _check_contact(tmp_path / "s")


def _check_contact(out):
    s = json.loads((out / "summary.json").read_text())
    assert s["contact"] == "on"
    d = np.genfromtxt(out / "probes.csv", delimiter=",", names=True, deletechars="")
    for col in ("sts.force", "sts.penetration", "sts.active", "strs.force", "strs.slipping"):
        assert col in d.dtype.names, col
        assert np.all(np.isfinite(d[col])), col
    assert np.all(d["sts.active"] == 0)  # the stowed faces' gaps stay positive (hinge bands out)
    with meshio.xdmf.TimeSeriesReader(out / "fields.xdmf") as reader:
        reader.read_points_cells()
        _, nodal, cells = reader.read_data(reader.num_steps - 1)
    assert {"displacement", "T0", "T1", "c_s"} <= set(nodal)
    panel, pressure = cells["plate"][0], cells["contact_pressure"][0]
    for k in range(1, 5):  # slaves: panels 2-4 on their neighbours, 1-2 on the satellite
        assert np.all(np.isfinite(pressure[panel == k])), k
    assert (out / "contact.png").stat().st_size > 1000
    assert (out / "picture_t0.5.png").stat().st_size > 5000  # Fig. 21-like view


def test_without_strs_only_panel_pairs_and_no_strs_probes():
    """``strs=False``: the contact term has the STS pairs (panel k+1 on panel k) only, and
    the probes have no strs.* columns; built once, sampled at t = 0."""
    mat = PlateMaterial(E=1.93e9, nu=0.3, rho=36.8, thickness=0.01)
    scene = deployment(MPI.COMM_WORLD, mat, contact=ContactSettings(strs=False), nx=2, ny=2)
    pairs = scene.contact.pairs
    assert [(p.slave, p.master) for p in pairs] == [
        (f"panel{k + 2}", f"panel{k + 1}") for k in range(3)]
    assert all(isinstance(scene.contact.bodies[p.master], Plate) for p in pairs)
    assert not any(n.startswith("strs.") for n in scene.probe_names)
    assert {f"sts.{c}" for c in ("force", "penetration", "active", "slipping")} \
        <= set(scene.probe_names)
    row = scene.sample()
    if MPI.COMM_WORLD.rank == 0:
        assert list(row) == scene.probe_names
