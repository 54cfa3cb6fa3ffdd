"""Newton's start of a generalized-alpha step (rftc_fem/integrators.py, ``predictor``) on the
stiff large-rotation release of docs/benchmarks.md (b2): an aluminium cantilever strip
(L/h = 100) released from its static deflection under P L^2/EI = 1.5 (tip 0.41 L).

The constant-velocity start q_n + h qd_n moves every node on a straight line off its arc and
stretches the fibres; with a membrane EA L^2/EI = 1.2e5 times stiffer than the bending, that
start holds a membrane energy of the order of the whole bending energy, and Newton needs
7-17 iterations a step. Starting from q_n (``"state"``) it needs 5, and the converged steps are the
same solution."""
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from forms import plate as plate_forms
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaArrays, AlphaParameters, GeneralizedAlpha
from rftc_fem.newton import NewtonSolver
from rftc_fem.plate import Plate, rectangle
from rftc_fem.simulation import Simulation, solve_static

L, B, H, E, RHO = 1.0, 0.25, 0.01, 70e9, 2700.0
EI = E * B * H**3 / 12.0
T1 = 2.0 * np.pi * L**2 / 1.8751**2 / np.sqrt(EI / (RHO * B * H))  # Euler-Bernoulli
STEPS = 4


def release(predictor: str, steps: int = STEPS):
    """4 steps of T1/50 after the release of the 8 x 2 cantilever: (per-step Newton
    iterations, final q, [(membrane, bending energy) of each step's start])."""
    plate = Plate(rectangle(MPI.COMM_WORLD, L, B, 8, 2),
                  PlateMaterial(E=E, nu=0.0, rho=RHO, thickness=H))
    bcs = [plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))]
    load = fem.Constant(plate.mesh, 0.0)
    dr = ufl.TestFunction(plate.V)
    ds_tip = plate.edge_measure(lambda x: np.isclose(x[0], L))
    static = MonolithicSystem([plate.r], [plate.elastic_residual() - load * dr[2] * ds_tip], bcs)
    P = 1.5 * EI / L**2
    assert solve_static(NewtonSolver(static, prefix="test_pred_static_"),
                        lambda s: setattr(load, "value", s * P / B), 5).status == "completed"
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(0.9), predictor=predictor)
    system = MonolithicSystem(
        [plate.r], [plate.dynamic_residual(alpha.acceleration, alpha.velocity)], bcs)
    alpha.set_initial(acceleration=plate.initial_acceleration(bcs))
    eps0, kappa = plate_forms.membrane_strain(plate.r), plate_forms.curvature(plate.r)
    energies = [compat.form(0.5 * E * H * ufl.inner(eps0, eps0) * plate.dx),
                compat.form(E * H**3 / 24.0 * ufl.inner(kappa, kappa) * plate.dx)]
    sim = Simulation(system, [alpha], prefix="test_pred_")
    its, starts = [], []
    solve = sim.newton.solve

    def recording_solve():
        starts.append([fem.assemble_scalar(f) for f in energies])
        rep = solve()
        its.append(rep.iterations)
        return rep

    sim.newton.solve = recording_solve
    st = sim.run(0.0, steps * T1 / 50, T1 / 50)
    assert st.status == "completed" and st.rejected_steps == 0
    return its, plate.r.x.array.copy(), np.array(starts)


@pytest.fixture(scope="module")
def runs():
    return {p: release(p) for p in ("velocity", "state")}


def test_state_start_converges_in_newton_iterations(runs):
    its, _, _ = runs["state"]
    assert len(its) == STEPS and max(its) <= 6          # measured 5 5 5 5
    assert sum(runs["velocity"][0]) >= sum(its) + 10    # measured 5 7 17 9


def test_velocity_start_stretches_the_fibres(runs):
    """From the second step on (qd_n != 0), the straight-line start holds a membrane energy
    of the order of the bending energy of the whole plate (measured 0.6-1.9 times it); the
    state start only that of the converged q_n (< 1e-3 of it)."""
    um_v, ub_v = runs["velocity"][2][1:].T
    um_s, ub_s = runs["state"][2][1:].T
    assert np.all(um_v > 0.5 * ub_v)
    assert np.all(um_s < 1e-3 * ub_s)


def test_converged_steps_do_not_depend_on_the_start(runs):
    q_v, q_s = runs["velocity"][1], runs["state"][1]
    assert np.abs(q_v - q_s).max() <= 1e-12 * np.abs(q_s).max()  # measured 1.8e-15


def test_predictor_choices():
    q = np.array([1.0, 2.0])
    al = AlphaArrays(q, AlphaParameters(0.9), predictor="state")
    al.set_initial(velocity=np.array([3.0, -1.0]))
    al.prepare(0.1)
    assert np.array_equal(q, [1.0, 2.0])
    al.predictor = "velocity"
    al.prepare(0.1)
    assert np.allclose(q, [1.3, 1.9], rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="predictor"):
        AlphaArrays(q, AlphaParameters(0.9), predictor="taylor")


def test_predictor_option_sets_every_alpha_state():
    plate = Plate(rectangle(MPI.COMM_WORLD, 1.0, 0.5, 2, 1),
                  PlateMaterial(E=E, nu=0.0, rho=RHO, thickness=H))
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(0.9))
    system = MonolithicSystem(
        [plate.r], [plate.dynamic_residual(alpha.acceleration, alpha.velocity)], [])
    opts = PETSc.Options()
    try:
        opts["test_pred_opt_predictor"] = "state"
        Simulation(system, [alpha], prefix="test_pred_opt_")
        assert alpha.predictor == "state"
        opts["test_pred_opt_predictor"] = "taylor"
        with pytest.raises(ValueError, match="predictor"):
            Simulation(system, [alpha], prefix="test_pred_opt_")
    finally:
        opts.delValue("test_pred_opt_predictor")
