"""Spin-up of a flexible beam on a prescribed hub (Simo & Vu-Quoc 1986), scripts/checks/spin_up.py.

Benchmark: J.C. Simo, L. Vu-Quoc, "On the dynamics of flexible beams under large overall
motions - the plane case: Part II", J. Appl. Mech. 53 (1986) 855-863 (L = 10 m, EI = 1.4e4,
EA = 2.8e7, rhoA = 1.2, omega ramped to 6 rad/s in 15 s). Its published curves are not
available to this project as numbers, so the reference is computed here by independent code
(tests/beam_reference.py: a planar absolute-coordinate beam with the geometrically exact
curvature, root eliminated kinematically, SciPy's error-controlled Radau IIA), and the
benchmark's qualitative claim is checked directly: the linear floating-frame model of the
same beam diverges once omega exceeds the first bending frequency (3.8 rad/s), the plate
does not.
"""
import numpy as np
import pytest

from beam_reference import PlanarBeam, linear_floating_frame, spin_up
from conftest import load_script

T_END = 12.0  # past omega = 3.8 rad/s (t ~ 8.5 s) and the peak lag (t ~ 7 s)


def omega_dot(su, t: float) -> float:
    """d omega/dt of Eq. (54)'s first branch."""
    return su.OMEGA_S / su.T_S * (1.0 - np.cos(2 * np.pi * t / su.T_S)) if t < su.T_S else 0.0


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    su = load_script("checks/spin_up")
    out = tmp_path_factory.mktemp("spin_up")
    summary = su.run(out, nx=10, dt=0.01, t_end=T_END, progress=False, write_every=200)
    d = np.genfromtxt(out / "probes.csv", delimiter=",", names=True, deletechars="")
    times = d["t"][::10]
    ref = spin_up(PlanarBeam(su.LENGTH, su.EA, su.EI, su.RHO_A, 10), su.spin_angle,
                  su.spin_rate, lambda t: omega_dot(su, t), times)
    lin = linear_floating_frame(su.LENGTH, su.EI, su.RHO_A, 10, su.spin_rate,
                                lambda t: omega_dot(su, t), times)
    return su, summary, {k: d[k][::10] for k in d.dtype.names}, ref, lin


@pytest.mark.slow
def test_spin_up_matches_independent_beam(runs):
    """Tip transverse / axial displacement in the hub frame vs the independent beam.

    Frames: the hub turns by +theta about y, carrying x toward -z; in the reference's plane
    (a, b) = (x, -z) that is a counter-clockwise turn, so the hub-frame z deflection is w = -v.
    """
    su, summary, d, ref, _ = runs
    assert summary["status"] == "completed"
    # the time breakdown of run_scene (rftc_fem/profiling.py), here without cli.parse
    parts = summary["timings_rank0"]
    n_its = summary["newton_iterations"]
    assert parts["assemble_jacobian"]["count"] == parts["factorization"]["count"] == n_its
    assert "contact" not in parts and "shadow" not in parts  # not modelled, not run
    assert 1.0 <= summary["step_cost"]["ratio"] < 20.0
    w_ref, u_ref = -ref["v"], ref["u"]
    amp = np.abs(w_ref).max()
    assert 0.3 < amp < 1.0  # the beam lags by a large fraction of a metre
    assert np.abs(d["tip.w"] - w_ref).max() < 1e-2 * amp
    assert np.abs(d["tip.u"] - u_ref).max() < 2e-2 * np.abs(u_ref).max()


@pytest.mark.slow
def test_spin_up_no_spurious_softening(runs):
    """Bounded plate vs diverging linear floating frame; constraints and omega followed."""
    su, _, d, _, lin = runs
    assert np.abs(d["tip.w"]).max() < 0.1 * su.LENGTH
    assert abs(d["tip.w"][-1]) < 0.5 * np.abs(d["tip.w"]).max()  # settling, not growing
    assert lin["success"]
    assert np.abs(lin["v"][-1]) > su.LENGTH  # exponential growth past omega = omega_1
    assert np.nanmax(d["clamp.residual"]) < 1e-8
    # the angle is prescribed exactly; its velocity comes out of the generalized-alpha update,
    # O(dt^2) = O(1e-4) relative at dt = 0.01 s
    assert np.abs(d["hub.wy"] - d["omega_prescribed"]).max() < 1e-4 * su.OMEGA_S


def test_spin_up_material_matches_beam_data():
    su = load_script("checks/spin_up")
    m = su.strip_material(0.5)
    b = 0.5
    assert np.isclose(m.E * m.thickness**3 * b / 12.0, su.EI, rtol=1e-12)
    assert np.isclose(m.E * m.thickness * b, su.EA, rtol=1e-12)
    assert np.isclose(m.rho * m.thickness * b, su.RHO_A, rtol=1e-12)
    with pytest.raises(ValueError, match="width"):
        su.strip_material(0.0)
