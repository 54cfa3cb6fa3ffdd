"""Thermoelastic coupling (Eqs. 3-10 with Sec. 4): thermal bending, thermal buckling, the
coupled Jacobian, and the paper's two validations (Sec. 6) run as scripts with --quick."""
import json

import numpy as np
import pytest
import scipy.linalg
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from conftest import run_script
from forms import plate as plate_forms
from forms.heat import ThermalMaterial
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.newton import NewtonSolver
from rftc_fem.plate import Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.simulation import solve_static
from rftc_fem.thermal import Sun, ThermalPlate
from rftc_fem.thermal_scene import coupled_residuals

E, ALPHA, H = 1.93e9, 2.3e-5, 0.01


def _dense(A):
    """Dense copy of a (serial) PETSc matrix; Mat.convert without ``out`` works in place."""
    B = PETSc.Mat()
    A.convert("dense", B)
    return B.getDenseArray().copy()


def _static(plate, bcs, extra=None, set_load=None, steps=1, prefix="rftc_t_"):
    F = plate.elastic_residual() if extra is None else plate.elastic_residual() + extra
    newton = NewtonSolver(MonolithicSystem([plate.r], [F], bcs), prefix=prefix)
    return newton, (lambda: solve_static(newton, set_load or (lambda s: None), steps))


# ## Thermal bending
# A free plate (held at its centre by r, r_x, r_y only) under uniform T1 is stress free at
# kappa = -alpha T1 in both directions (docs/model.md, sign). w = -alpha T1 (x^2 + y^2)/2 is
# bicubic, so the linear model reproduces it to round-off; the nonlinear one needs membrane
# strain of order (kappa L)^2 for the doubly curved shape (Gauss), hence small kappa L = 1e-4
# and a tolerance 1e-3 on the curvature.
@pytest.mark.parametrize("linear,tol", [(True, 1e-9), (False, 1e-3)])
def test_free_plate_takes_the_stress_free_curvature(linear, tol):
    a, b = 1.0, 0.5
    mat = PlateMaterial(E=E, nu=0.3, rho=1.0, thickness=H, alpha_x=ALPHA, alpha_y=ALPHA)
    plate = Plate(rectangle(MPI.COMM_WORLD, a, b, 4, 2), mat, linear=linear)
    T1 = fem.Constant(plate.mesh, 1e-4 / (ALPHA * a))
    plate.T1 = T1
    centre = plate.vertices_where(lambda x: np.isclose(x[0], 0.5 * a) & np.isclose(x[1], 0.5 * b))
    _, solve = _static(plate, [plate.fix(centre, ("r", "r_x", "r_y"))], prefix="rftc_free_")
    assert solve().status == "completed"
    kappa = plate_forms.curvature(plate.r) if not linear else plate.strains()[1]
    probes = PlateProbes(plate.mesh, {"A": (0.3 * a, 0.6 * b), "B": (0.9 * a, 0.1 * b)},
                         {"kxx": kappa[0], "kyy": kappa[1], "kxy": kappa[2]})
    vals = MPI.COMM_WORLD.bcast(probes.values(), root=0).reshape(2, 3)
    k_ref = -ALPHA * T1.value
    assert np.abs(vals[:, 0] / k_ref - 1.0).max() < tol, vals
    assert np.abs(vals[:, 1] / k_ref - 1.0).max() < tol, vals
    assert np.abs(vals[:, 2] / k_ref).max() < tol, vals
    U = compat.assemble_scalar(compat.form(plate.strain_energy()))
    U_flat = compat.assemble_scalar(compat.form(
        plate.strain_energy_density(plate.R, None, T1) * plate.dx))
    assert U / U_flat < tol**2 if linear else U / U_flat < 1e-4, (U, U_flat)


# A cantilever strip (nu = 0, expansion along x only: a beam) under uniform T1:
# w_tip = -alpha T1 L^2 / 2 (bends away from the hot side). Exact for the linear model; the
# nonlinear arc differs by O((alpha T1 L)^2) = 1e-6. (With alpha_y = alpha the clamp also
# holds the cross-curvature at the root and the tip centre moves by -alpha T1 b^2/24 more.)
@pytest.mark.parametrize("linear,tol", [(True, 1e-9), (False, 1e-5)])
def test_cantilever_strip_thermal_tip_deflection(linear, tol):
    L = 1.0
    mat = PlateMaterial(E=E, nu=0.0, rho=1.0, thickness=H, alpha_x=ALPHA, alpha_y=0.0)
    plate = Plate(rectangle(MPI.COMM_WORLD, L, 0.1, 8, 1), mat, linear=linear)
    T1 = fem.Constant(plate.mesh, 1e-3 / (ALPHA * L))
    plate.T1 = T1
    clamp = plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))
    _, solve = _static(plate, [clamp], prefix="rftc_strip_")
    assert solve().status == "completed"
    probes = PlateProbes(plate.mesh, {"tip": (L, 0.05)}, {"w": plate.r[2] - plate.R[2]})
    w = MPI.COMM_WORLD.bcast(probes.values(), root=0)[0]
    ref = -ALPHA * T1.value * L**2 / 2.0
    assert abs(w / ref - 1.0) < tol, (w, ref)


# ## Thermal buckling of a strip clamped at both ends (nu = 0)
# Expansion along x only (alpha_y = 0, nu = 0: the strip is a beam and its pre-buckling state
# is exactly flat and stress free but for N_x = -E h alpha T0; with alpha_y = alpha the clamps
# would also hold the cross-expansion and the flat state would not be the pre-buckling state).
# Linear buckling: K0 v = -dT KG v with KG = dK/dT0 at the flat state (K is affine in T0
# there); closed form pi^2 h^2 / (3 alpha L^2) = 14.30 K for L = 1 m, h = 0.01 m.
# Post-buckling (inextensional, first order): midspan w = (2L/pi) sqrt(alpha (dT - dT_cr)).
# The imperfection: a pressure of 1 Pa, midspan deflection q L^4/(384 EI) = 1.6e-5 m (0.1 % of
# the post-buckling amplitude at 2 dT_cr). Much smaller and the static Newton path crosses the
# bifurcation on the unstable near-flat branch (a static solve does not see stability).
L_B = 1.0
DT_CR = np.pi**2 * H**2 / (3.0 * ALPHA * L_B**2)


def _strip(linear=False):
    mat = PlateMaterial(E=E, nu=0.0, rho=1.0, thickness=H, alpha_x=ALPHA, alpha_y=0.0)
    plate = Plate(rectangle(MPI.COMM_WORLD, L_B, 0.05, 16, 1), mat, linear=linear)
    T0 = fem.Constant(plate.mesh, 0.0)
    plate.T0 = T0
    bcs = [plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0) |
                                          np.isclose(x[0], L_B)))]
    return plate, T0, bcs


@pytest.mark.serial
def test_linear_buckling_temperature():
    plate, T0, bcs = _strip()
    newton, _ = _static(plate, bcs, prefix="rftc_eig_")
    system = newton.system
    system.gather(system.x)

    def K(temp):
        T0.value = temp
        system.jacobian(None, system.x, system.A, system.A)
        return _dense(system.A)

    K0, K1 = K(0.0), K(1.0)
    ev = scipy.linalg.eigvals(K0, -(K1 - K0))
    ev = ev[np.isfinite(ev)].real
    dT_cr = ev[ev > 0].min()
    assert abs(dT_cr / DT_CR - 1.0) < 0.05, (dT_cr, DT_CR)
    assert abs(dT_cr / DT_CR - 1.0) < 1e-3  # 16 bicubic elements: much better than asked


@pytest.fixture(scope="module")
def buckling_path():
    """Midspan deflection against T0 for the nonlinear and the linear strip."""
    out = {}
    for linear in (False, True):
        plate, T0, bcs = _strip(linear)
        q = fem.Constant(plate.mesh, 1.0)
        extra = -q * ufl.TestFunction(plate.V)[2] * plate.dx
        dT_max = 3.0 * DT_CR
        path = []
        probes = PlateProbes(plate.mesh, {"C": (0.5 * L_B, 0.025)},
                             {"w": plate.r[2] - plate.R[2]})

        def record(s):
            w = MPI.COMM_WORLD.bcast(probes.values(), root=0)[0]
            path.append((s * dT_max, w))

        newton, _ = _static(plate, bcs, extra, prefix=f"rftc_buck{int(linear)}_")
        stats = solve_static(newton, lambda s: setattr(T0, "value", s * dT_max), 30,
                             after_step=record)
        assert stats.status == "completed"
        out["linear" if linear else "nonlinear"] = np.array(path)
    return out


def test_post_buckling_amplitude(buckling_path):
    p = buckling_path["nonlinear"]
    for factor in (2.0, 3.0):
        k = int(np.argmin(np.abs(p[:, 0] - factor * DT_CR)))
        dT, w = p[k]
        ref = 2.0 * L_B / np.pi * np.sqrt(ALPHA * (dT - DT_CR))
        assert abs(abs(w) / ref - 1.0) < 0.05, (factor, w, ref)


def test_onset_of_large_deflection_is_the_buckling_temperature(buckling_path):
    """w^2 is linear in T0 past the bifurcation; its zero is the onset temperature."""
    p = buckling_path["nonlinear"]
    post = p[(p[:, 0] > 1.5 * DT_CR)]
    slope, intercept = np.polyfit(post[:, 0], post[:, 1] ** 2, 1)
    onset = -intercept / slope
    assert abs(onset / DT_CR - 1.0) < 0.05, (onset, DT_CR)
    assert abs(slope / ((2 * L_B / np.pi) ** 2 * ALPHA) - 1.0) < 0.05
    pre = p[p[:, 0] < 0.5 * DT_CR]
    assert np.abs(pre[:, 1]).max() < 1e-2 * np.abs(p[:, 1]).max()  # small before


def test_linear_model_shows_no_softening(buckling_path):
    p = buckling_path["linear"]
    assert np.abs(p[:, 1] / p[0, 1] - 1.0).max() < 1e-9, p[[0, -1]]


# ## Consistent coupled Jacobian (Eq. 69)
# Deformed, heated, radiating plate with the sun's incidence from the deformed normal (RFTC):
# every block of the assembled Jacobian against central differences of the residual.
@pytest.mark.serial
def test_monolithic_jacobian_matches_finite_differences():
    mat = PlateMaterial(E=E, nu=0.3, rho=36.8, thickness=H, alpha_x=ALPHA, alpha_y=ALPHA)
    plate = Plate(rectangle(MPI.COMM_WORLD, 1.0, 0.8, 2, 2), mat)
    tmat = ThermalMaterial(1.5, 921.0, absorptivity_top=0.8, absorptivity_bottom=0.6,
                           emissivity_top=0.8, emissivity_bottom=0.7, reference_temperature=290.0)
    thermal = ThermalPlate(plate, tmat, model="rftc", sun=Sun(1350.0, 1.0, 0.5))
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(0.6))
    system = MonolithicSystem(*coupled_residuals(plate, thermal, alpha))
    for it in (alpha, thermal.integrator):
        it.prepare(0.01)
    rng = np.random.default_rng(1)
    plate.r.x.array[:] += 1e-2 * rng.standard_normal(plate.r.x.array.shape)
    thermal.T.x.array[:] = 20.0 * rng.standard_normal(thermal.T.x.array.shape)
    system.gather(system.x)
    x0 = system.x.copy()
    system.jacobian(None, x0, system.A, system.A)
    J = _dense(system.A)
    n_r = plate.num_dofs
    b = system.b.duplicate()
    J_fd = np.zeros_like(J)
    for j in range(J.shape[1]):
        eps = 1e-6 if j < n_r else 1e-3
        cols = []
        for sgn in (1.0, -1.0):
            x = x0.copy()
            x.array[j] += sgn * eps
            system.residual(None, x, b)
            cols.append(b.array.copy())
        J_fd[:, j] = (cols[0] - cols[1]) / (2 * eps)
    blocks = {"rr": (slice(0, n_r), slice(0, n_r)), "rT": (slice(0, n_r), slice(n_r, None)),
              "Tr": (slice(n_r, None), slice(0, n_r)), "TT": (slice(n_r, None), slice(n_r, None))}
    for name, (i, j) in blocks.items():
        err = np.abs(J[i, j] - J_fd[i, j]).max() / np.abs(J[i, j]).max()
        assert err < 1e-5, (name, err)
    assert np.abs(J[blocks["Tr"]]).max() > 0.0  # the heat load depends on the positions


# ## The paper's validations as scripts (--quick: coarse mesh, short time)
def _summary(path):
    return json.loads((path / "summary.json").read_text())


def _probes(path):
    return np.genfromtxt(path / "probes.csv", delimiter=",", names=True, deletechars="")


def _quick_runs(factory, script: str, option: str, values) -> dict:
    """scripts/<script>.py --quick once per value of --<option>: {value: output dir}."""
    out = {}
    for value in values:
        d = factory.mktemp(f"{script}_{value}")
        run_script(script, "--quick", "--no-progress", f"--{option}", value, "--out", str(d))
        out[value] = d
    return out


@pytest.fixture(scope="module")
def clamped_runs(tmp_path_factory):
    """Sec. 6.1 --quick (8 x 4 elements, 1 s = 3.5 K of T0) with both plate models."""
    return _quick_runs(tmp_path_factory, "clamped_plate_thermal", "model", ("nonlinear", "linear"))


# Fig. 7: T0 = q t/(rho c h) exactly; T1 = q/(2 kbar)(1 - e^{-t/tau}) up to the trapezoidal
# rule's O((dt/tau)^2) (dt = 0.02 s, tau = 0.19 s).
def test_clamped_plate_temperatures(clamped_runs):
    for model, d in clamped_runs.items():
        s = _summary(d)
        assert s["status"] == "completed", model
        assert abs(s["checks"]["T0_over_closed_form"] - 1.0) < 1e-10, model
        assert abs(s["checks"]["T1_over_closed_form"] - 1.0) < 1e-3, model


# Fig. 8: past the buckling temperature the nonlinear plate deflects by about
# (2l/pi) sqrt(alpha (T0 - T_cr)) (strip estimate: 18 mm at T0 = 3.1 K); the linear model
# bends only under T1 (sub-millimetre).
def test_clamped_plate_nonlinear_softens_linear_does_not(clamped_runs):
    w_nl = np.abs(_probes(clamped_runs["nonlinear"])["P.w"]).max()
    w_lin = np.abs(_probes(clamped_runs["linear"])["P.w"]).max()
    s = _summary(clamped_runs["nonlinear"])
    T0 = _probes(clamped_runs["nonlinear"])["P.T0"][-1]
    estimate = 2 * 4.0 / np.pi * np.sqrt(2.3e-5 * (T0 - s["checks"]["T_cr_strip_nu0"]))
    assert w_nl > 20.0 * w_lin, (w_nl, w_lin)
    assert 0.5 < w_nl / estimate < 1.5, (w_nl, estimate)  # a plate with nu = 0.3, not a strip
    for name in ("temperature.png", "deflection.png", "fields.xdmf", "fields/mesh.h5"):
        assert (clamped_runs["nonlinear"] / name).exists(), name


@pytest.fixture(scope="module")
def cantilever_runs(tmp_path_factory):
    """Sec. 6.2 --quick (4 x 2 elements, 8 s = 6 periods), linear plate model."""
    return _quick_runs(tmp_path_factory, "cantilever_thermal", "flux", ("coupled", "constant"))


# Fig. 11: with the flux following the deformed normal the amplitude grows (measured
# +0.026 1/s, x1.036 per cycle); with constant flux it stays (measured 3e-5 1/s, i.e. 0.2 %
# over the run -- generalized-alpha's dissipation at omega dt = 0.1 is of that order).
def test_cantilever_coupled_flux_amplitude_grows(cantilever_runs):
    c = _summary(cantilever_runs["coupled"])
    assert c["status"] == "completed"
    assert c["checks"]["growth_rate_per_s"] > 0.01, c["checks"]
    amp = np.array(c["checks"]["amplitudes"])
    assert np.all(np.diff(amp) > 0.0), amp  # from cycle to cycle


def test_cantilever_constant_flux_amplitude_stays(cantilever_runs):
    k = _summary(cantilever_runs["constant"])
    assert k["status"] == "completed"
    assert abs(k["checks"]["growth_rate_per_s"]) < 1e-3, k["checks"]


def test_cantilever_staggered_option(tmp_path, cantilever_runs):
    """The staggered scheme (heat with r_n, then mechanics) also shows the growth; its
    explicit geometric lag adds to the destabilising lag (docs/thermal.md)."""
    run_script("cantilever_thermal", "--quick", "--no-progress", "--coupling", "staggered",
               "--out", str(tmp_path))
    s, c = _summary(tmp_path), _summary(cantilever_runs["coupled"])
    assert s["coupling"] == "staggered" and s["status"] == "completed"
    assert s["checks"]["growth_rate_per_s"] > 0.01
    assert abs(s["checks"]["growth_rate_per_s"] / c["checks"]["growth_rate_per_s"] - 1) < 0.2


@pytest.mark.mpi
def test_cantilever_two_ranks_match_serial(tmp_path, cantilever_runs):
    run_script("cantilever_thermal", "--quick", "--no-progress", "--t-end", "2.0",
               "--out", str(tmp_path), ranks=2)
    p, s = _probes(tmp_path), _probes(cantilever_runs["coupled"])
    n = len(p)
    assert _summary(tmp_path)["mpi_ranks"] == 2
    for name in ("P.T1", "P.w"):
        scale = np.abs(s[name][:n]).max()
        assert np.abs(p[name] - s[name][:n]).max() < 1e-8 * scale, name
