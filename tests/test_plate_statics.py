"""Static plate checks against closed forms (Timoshenko & Woinowsky-Krieger; Euler's elastica)."""
import numpy as np
import pytest


# Tolerance 0.1 %: the 16x16 BFS discretisation error of the clamped plate is 1e-5 relative
# (docs/design.md, section 2); the nonlinear model at w/h ~ 1e-3 adds ~1e-6.
@pytest.mark.parametrize("linear", [True, False])
def test_clamped_square_plate(verification, linear):
    s = verification.main("clamped-plate", nx=16, ny=16, linear=linear)
    w, ref = s["result"]["w_center"], s["reference"]["w_center"]
    assert s["status"] == "completed"
    assert abs(w / ref - 1.0) < 1e-3


@pytest.mark.parametrize("linear", [True, False])
def test_simply_supported_square_plate(verification, linear):
    s = verification.main("simply-supported-plate", nx=16, ny=16, linear=linear)
    w, ref = s["result"]["w_center"], s["reference"]["w_center"]
    assert abs(w / ref - 1.0) < 1e-3


def test_clamped_plate_converges_under_refinement(verification):
    coarse = [verification.main("clamped-plate", nx=n, ny=n, linear=True)["result"]["w_center"]
              for n in (4, 8, 16)]
    fine = verification.main("clamped-plate", nx=32, ny=32, linear=True)["result"]["w_center"]
    errs = [abs(c - fine) for c in coarse]
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(rates > 1.8), rates  # bicubic Hermite: O(h^2) or better for w at the centre


# A strip (nu = 0) under the end moment M = 2 pi EI / L rolls into a full circle: the tip
# returns to the root. 1 % of L as the issue asks; the discretisation error seen is 6e-4 L.
def test_cantilever_rolls_into_full_circle(verification):
    s = verification.main("cantilever-moment", turns=1.0, nx=16, steps=20)
    tip = np.array(s["result"]["tip"])
    assert s["status"] == "completed"
    assert np.linalg.norm(tip - [0.0, 0.05, 0.0]) < 0.01 * 1.0


def test_cantilever_half_turn_is_a_half_circle(verification):
    s = verification.main("cantilever-moment", turns=0.5, nx=16, steps=10)
    tip, ref = np.array(s["result"]["tip"]), np.array(s["reference"]["tip"])
    assert np.linalg.norm(tip - ref) < 0.01 * 1.0
    assert abs(ref[2] - 2.0 / np.pi) < 1e-12  # the reference itself: tip at height 2R = 2L/pi


# Objectivity: a finite rigid motion is strain free, so Q_e = 0 up to round-off. Round-off
# of one strain is ~10 eps; the force scale of an element is E h a_e b_e.
def test_rigid_motion_produces_no_elastic_force(verification):
    s = verification.main("rigid-motion")
    scale = s["reference"]["force_scale"]
    assert s["result"]["max_elastic_force"] < 1e3 * np.finfo(float).eps * scale
