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


# ## Selective integration: the normal membrane strains at 2x2 points (Plate(membrane=
# "reduced"), docs/model.md "Quadrature")
def _stiffness(nx: int, ny: int, membrane: str) -> tuple[np.ndarray, object]:
    """Dense elastic stiffness of a free flat 1.25 x 1 plate, and the plate."""
    from mpi4py import MPI

    from forms.plate import PlateMaterial
    from rftc_fem.assembly import MonolithicSystem
    from rftc_fem.plate import Plate, rectangle
    plate = Plate(rectangle(MPI.COMM_SELF, 1.25, 1.0, nx, ny),
                  PlateMaterial(E=1.93e9, nu=0.3, rho=36.8, thickness=0.01), membrane=membrane)
    system = MonolithicSystem([plate.r], [plate.elastic_residual()], [])
    system.gather(system.x)
    system.jacobian(None, system.x, system.A, system.A)
    K = system.A.convert("dense").getDenseArray()
    return 0.5 * (K + K.T), plate


@pytest.mark.serial
@pytest.mark.parametrize("membrane, free_modes", [("full", 6), ("reduced", 8)])
def test_zero_energy_modes_of_each_membrane_rule(membrane, free_modes):
    """Free: the 6 rigid motions, and with the reduced rule 2 more, whatever the mesh (nodal
    positions zero, uniform in-plane slopes r_x.e_x or r_y.e_y: their normal strains vanish
    at the 2x2 points of every cell). Clamped at x = 0 (every slot held): none."""
    for n in ((4, 2), (6, 3)):
        K, plate = _stiffness(*n, membrane)
        ev = np.linalg.eigvalsh(K)
        tol = 1e-9 * ev.max()
        assert int(np.sum(np.abs(ev) < tol)) == free_modes, n
        blocks = plate.dofs(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))
        held = (3 * blocks[:, None] + np.arange(3)).ravel()
        free = np.setdiff1d(np.arange(K.shape[0]), held)
        assert np.linalg.eigvalsh(K[np.ix_(free, free)]).min() > tol, n


def test_energy_terms_add_up_to_the_energy_density():
    """W_n + W_s + W_b of forms.plate.strain_energy_terms is W, at a strained, heated state."""
    from mpi4py import MPI

    from forms import plate as plate_forms
    from forms.plate import PlateMaterial
    from rftc_fem import compat
    from rftc_fem.plate import Plate, rectangle
    plate = Plate(rectangle(MPI.COMM_SELF, 1.0, 0.5, 2, 2),
                  PlateMaterial(E=7e10, nu=0.3, rho=1.0, thickness=0.01, alpha_x=2e-5,
                                alpha_y=2e-5))
    rng = np.random.default_rng(3)
    plate.r.x.array[:] += 1e-2 * rng.standard_normal(plate.r.x.array.size)
    eps0, kappa = plate.strains()
    m = plate.c
    T0, T1 = 40.0, -300.0
    parts = plate_forms.strain_energy_terms(eps0, kappa, m.E, m.nu, m.thickness, plate.alpha,
                                            T0, T1)
    W = compat.assemble_scalar(compat.form(plate.strain_energy_density(None, T0, T1) * plate.dx))
    terms = [compat.assemble_scalar(compat.form(w * plate.dx)) for w in parts]
    assert all(t > 0.0 for t in terms)
    assert abs(sum(terms) / W - 1.0) < 1e-12


# The tip-loaded strip of scripts/bench/bench_exudyn.py, case (a), against its extensible
# elastica (P L^2/EI = 1.5, tip deflection 0.41 L). Measured: full rule 8.1e-3 (4 x 1) and
# 3.7e-4 (8 x 2) of the tip deflection, reduced 1.4e-4 and 9.3e-6 (Exudyn's reduced-
# integration plate element: 4.7e-4 and 1.6e-4, docs/benchmarks.md).
@pytest.mark.serial
def test_reduced_membrane_rule_lifts_the_locking_of_a_coarse_strip():
    from conftest import load_script
    bench = load_script("bench/bench_exudyn")
    ref = bench.elastica_tip(bench.ALPHA_STATIC)
    err = {}
    for nx, ny in ((4, 1), (8, 2)):
        for membrane in ("full", "reduced"):
            r = bench.ours_static(nx, ny, bench.ALPHA_STATIC, 5, membrane)
            assert r["status"] == "completed"
            err[membrane, nx] = float(np.linalg.norm(r["tip"] - ref) / ref[1])
    assert err["reduced", 4] < 5e-4 < err["full", 4]
    assert err["reduced", 4] < err["full", 4] / 20.0
    assert err["reduced", 8] < 3e-5
    # converging: at least h^3 from 4 x 1 to 8 x 2 (measured h^3.9)
    assert err["reduced", 8] < err["reduced", 4] / 8.0
