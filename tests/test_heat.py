"""Heat conduction with solar radiation (paper Sec. 4, Eqs. 35-48, 66-68) against closed forms.

The plate data are the paper's (Sec. 6.1). Every heat test runs on a coarse mesh: the fields
of the uniform-flux and radiative cases are uniform, so one element is exact; the in-plane
mode needs a few elements and says which.
"""
import numpy as np
import pytest
import scipy.linalg
import ufl
from mpi4py import MPI

from forms.heat import STEFAN_BOLTZMANN, ThermalMaterial
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.elements import scalar_hermite_space
from rftc_fem.newton import NewtonSolver
from rftc_fem.plate import Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.simulation import Simulation
from rftc_fem.thermal import Sun, ThermalPlate

L, W, H = 4.0, 2.0, 0.01
RHO, C, K = 36.8, 921.0, 1.5
Q_TOP, Q_BOTTOM = 1067.0, 300.0
TAU = RHO * C * H**2 / (12.0 * K)  # Galerkin T1 time constant, 0.19 s


def radiative_balance(absorbed_top: float, absorbed_bottom: float, kbar: float, h: float,
                      mat: ThermalMaterial, ambient_temperature: float = 0.0):
    """Steady uniform (T0, T1) of a plate absorbing fixed fluxes and emitting on both faces.

    Solves q^+ + q^- = 0 and kbar T1 = (q^+ - q^-)/2 (Eqs. 42-46 without rates and
    gradients) by Newton's method in floating point: the reference of the radiative test.
    """
    s = STEFAN_BOLTZMANN
    Tr, Ta4 = mat.reference_temperature, ambient_temperature**4
    zt, zb = mat.emissivity_top, mat.emissivity_bottom
    if zt + zb <= 0.0:
        raise ValueError("radiative balance needs a positive emissivity")
    Tm = ((absorbed_top + absorbed_bottom) / (s * (zt + zb)) + Ta4) ** 0.25
    x = np.array([Tm - Tr, 0.0])
    for _ in range(100):
        Tp, Tn = Tr + x[0] + 0.5 * h * x[1], Tr + x[0] - 0.5 * h * x[1]
        qp = absorbed_top - s * zt * (Tp**4 - Ta4)
        qm = absorbed_bottom - s * zb * (Tn**4 - Ta4)
        F = np.array([qp + qm, kbar * x[1] - 0.5 * (qp - qm)])
        dqp = -4.0 * s * zt * Tp**3
        dqm = -4.0 * s * zb * Tn**3
        J = np.array([[dqp + dqm, 0.5 * h * (dqp - dqm)],
                      [-0.5 * (dqp - dqm), kbar - 0.25 * h * (dqp + dqm)]])
        dx = np.linalg.solve(J, -F)
        x += dx
        if np.all(np.abs(dx) <= 1e-15 * (1.0 + np.abs(x))):
            break
    return float(x[0]), float(x[1])


def _plate(nx=1, ny=1, length=L, width=W):
    mat = PlateMaterial(E=1.93e9, nu=0.3, rho=RHO, thickness=H, alpha_x=2.3e-5, alpha_y=2.3e-5)
    return Plate(rectangle(MPI.COMM_WORLD, length, width, nx, ny), mat)


def _history(thermal, t_end, dt, point=(1.3, 0.7)):
    """(t, T0, T1) at a point, every step of a heat-only run (rank 0; broadcast)."""
    system = MonolithicSystem([thermal.T], [thermal.residual()])
    probes = PlateProbes(thermal.plate.mesh, {"P": point}, thermal.quantities())
    rows = []

    def record(t):
        v = probes.values()
        rows.append([t, *v] if v is not None else None)

    record(0.0)
    st = Simulation(system, [thermal.integrator], after_step=record).run(0.0, t_end, dt)
    assert st.status == "completed"
    return np.array(MPI.COMM_WORLD.bcast(rows if MPI.COMM_WORLD.rank == 0 else None, root=0))


@pytest.fixture(scope="module", params=["galerkin", "literal"])
def uniform_flux(request):
    """Free plate, sun flux 1067 W/m^2 on top (RFCT, alpha_0 = 0), 300 W/m^2 prescribed below,
    no emission; dt = TAU/20."""
    plate = _plate()
    th = ThermalPlate(plate, ThermalMaterial(K, C), model="rfct", sun=Sun(Q_TOP),
                      prescribed_bottom=Q_BOTTOM, variant=request.param)
    return request.param, _history(th, 20 * TAU, TAU / 20)


# The T0 equation is rho c h T0dot = q+ + q-: a linear solution that the theta-method and any
# T space reproduce to round-off.
def test_uniform_flux_T0_grows_linearly(uniform_flux):
    _, d = uniform_flux
    exact = (Q_TOP + Q_BOTTOM) * d[:, 0] / (RHO * C * H)
    assert np.abs(d[:, 1] - exact).max() <= 1e-12 * exact.max()


def test_uniform_flux_T1_steady_value(uniform_flux):
    _, d = uniform_flux
    T1_inf = (Q_TOP - Q_BOTTOM) / (2.0 * K)
    assert abs(d[-1, 2] / T1_inf - 1.0) < 1e-6  # after 20 time constants (e^-20 = 2e-9)


# Galerkin: rho c h^3/12 T1dot + kbar h T1 = (h/2)(q+ - q-), so T1 = T1_inf (1 - e^{-t/tau}).
# The trapezoidal rule gives T1_n = T1_inf (1 - g^n), g = (1 - dt/2tau)/(1 + dt/2tau) exactly
# (to round-off); against the continuous exponential its error is O((dt/tau)^2) = 2e-4 T1_inf.
# Literal Eq. (47): b1 = 0, T1 = T1_inf from the first step on.
def test_uniform_flux_T1_history(uniform_flux):
    variant, d = uniform_flux
    T1_inf = (Q_TOP - Q_BOTTOM) / (2.0 * K)
    t, T1 = d[1:, 0], d[1:, 2]
    if variant == "galerkin":
        dt = TAU / 20
        g = (1.0 - 0.5 * dt / TAU) / (1.0 + 0.5 * dt / TAU)
        n = np.rint(t / dt)
        assert np.abs(T1 - T1_inf * (1.0 - g**n)).max() < 1e-10 * T1_inf
        assert np.abs(T1 - T1_inf * (1.0 - np.exp(-t / TAU))).max() < 1e-3 * T1_inf
        # T1 at t = tau is (1 - 1/e) of its final value
        k = int(np.argmin(np.abs(t - TAU)))
        assert abs(T1[k] / T1_inf - (1.0 - np.exp(-1.0))) < 1e-3
    else:
        assert np.abs(T1 - T1_inf).max() < 1e-12 * T1_inf


@pytest.mark.parametrize("variant", ["galerkin", "literal"])
def test_radiative_equilibrium(variant):
    """alpha_m S0 absorbed on the upper face only, emission from both faces (steady)."""
    S0, am, z_top, z_bot = 1350.0, 0.8, 0.85, 0.6
    mat = ThermalMaterial(K, C, absorptivity_top=am, absorptivity_bottom=0.0,
                          emissivity_top=z_top, emissivity_bottom=z_bot)
    th = ThermalPlate(_plate(), mat, model="rfct", sun=Sun(S0), variant=variant,
                      ambient_temperature=3.0)
    th.T.x.array[0::2] = 300.0  # initial guess T0 = 300 K (T_r = 0: T0 is absolute)
    system = MonolithicSystem([th.T], [th.steady_residual()])
    rep = NewtonSolver(system, prefix="rftc_rad_").solve()
    assert rep.converged
    T0_ref, T1_ref = radiative_balance(am * S0, 0.0, K, H, mat, ambient_temperature=3.0)
    T0, T1 = th.T.x.array[0::2], th.T.x.array[1::2]
    assert np.abs(T0 / T0_ref - 1.0).max() < 1e-6, (T0.max(), T0_ref)
    assert np.abs(T1 / T1_ref - 1.0).max() < 1e-6, (T1.max(), T1_ref)


# An insulated strip with T0 = cos(pi x / L) keeps its shape and decays at
# kbar pi^2 / (rho c L^2). Q2 with 4 elements along L has an eigenvalue error of 2e-4
# (convergence study below); dt = 1/(40 rate) adds (rate dt)^2/12 = 5e-5. Asked: 1 %.
def test_in_plane_mode_decays_at_the_diffusion_rate():
    plate = _plate(4, 1)
    th = ThermalPlate(plate, ThermalMaterial(K, C), model="rfct", sun=Sun(0.0))
    th.set_temperature(lambda X: ufl.as_vector([ufl.cos(np.pi * X[0] / L), 0.0]))
    rate = K * np.pi**2 / (RHO * C * L**2)
    d = _history(th, 1.0 / rate, 1.0 / (40 * rate), point=(0.0, 0.5))
    measured = -np.log(d[-1, 1] / d[0, 1]) / d[-1, 0]
    assert abs(measured / rate - 1.0) < 0.01, (measured, rate)


def _lowest_conduction_eigenvalue(space: str, nx: int) -> float:
    """Smallest nonzero lambda of K v = lambda M v for the T0 equation on a strip (Neumann)."""
    msh = rectangle(MPI.COMM_SELF, L, 0.5, nx, 1)
    if space == "hermite":
        V, _ = scalar_hermite_space(msh)
    else:
        V = compat.function_space(msh, compat.lagrange_element(msh, int(space[1])))
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 8})
    Km = compat.assemble_matrix(compat.form(ufl.inner(ufl.grad(u), ufl.grad(v)) * dx))
    Mm = compat.assemble_matrix(compat.form(u * v * dx))
    ev = scipy.linalg.eigh(Km.convert("dense").getDenseArray(),
                           Mm.convert("dense").getDenseArray(), eigvals_only=True)
    return float(np.sort(ev)[1])


# Eigenvalue errors converge like h^{2p} (p: the energy-norm order): Q1 2, Q2 4, BFS 6.
# Measured on 4, 8, 16 elements: Q1 2.01, Q2 3.99, BFS 5.75 (still pre-asymptotic; 5.44
# between 4 and 8), hence the BFS bound 5.5 (docs/thermal.md has the table).
@pytest.mark.serial
@pytest.mark.parametrize("space,min_rate", [("Q1", 1.9), ("Q2", 3.8), ("hermite", 5.5)])
def test_conduction_convergence_order(space, min_rate):
    exact = (np.pi / L) ** 2
    errors = [abs(_lowest_conduction_eigenvalue(space, n) / exact - 1.0) for n in (4, 8, 16)]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert rates[-1] > min_rate, (errors, rates)


@pytest.mark.parametrize("kwargs,name", [
    ({"conductivity": -1.5}, "conductivity"),
    ({"specific_heat": -921.0}, "specific_heat"),
    ({"emissivity_top": 1.2}, "emissivity_top"),
    ({"emissivity_bottom": -0.1}, "emissivity_bottom"),
    ({"absorptivity_top": 2.0}, "absorptivity_top"),
])
def test_bad_thermal_input_names_the_parameter(kwargs, name):
    args = {"conductivity": K, "specific_heat": C, **kwargs}
    with pytest.raises(ValueError, match=name):
        ThermalMaterial(**args)


def test_bad_thickness_names_the_parameter():
    with pytest.raises(ValueError, match="thickness"):
        PlateMaterial(E=1.93e9, nu=0.3, rho=RHO, thickness=-0.01)


def test_bad_switches_are_refused():
    plate = _plate()
    with pytest.raises(ValueError, match="thermal model"):
        ThermalPlate(plate, ThermalMaterial(K, C), model="rftcx")
    with pytest.raises(ValueError, match="temperature space"):
        ThermalPlate(plate, ThermalMaterial(K, C), space="P7")
    with pytest.raises(ValueError, match="variant"):
        ThermalPlate(plate, ThermalMaterial(K, C), variant="exact")
    with pytest.raises(RuntimeError, match="no temperature unknowns"):
        ThermalPlate(plate, ThermalMaterial(K, C), model="rfc").residual()
