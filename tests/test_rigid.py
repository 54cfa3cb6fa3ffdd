"""Rigid hub with Cardan angles, the clamp constraint, and the coupled hub-array dynamics."""
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.joints import Clamp, RigidBodyTerm
from rftc_fem.newton import NewtonSolver
from rftc_fem.plate import Plate, rectangle
from rftc_fem.rigid import CardanFrame, RigidBody
from rftc_fem.simulation import Simulation, solve_static
from rftc_fem.spacecraft import hub_and_array

TABLE1 = PlateMaterial(E=1.93e9, nu=0.3, rho=36.8, thickness=0.01)


@pytest.mark.parametrize("seq", ["xyz", "zxy", "yxz"])
def test_cardan_derivatives_and_body_rates(seq):
    f = CardanFrame(seq)
    th, thd = np.array([0.3, -0.4, 1.1]), np.array([0.2, 0.5, -0.7])
    A = f.matrix(th)
    _, dA, ddA = f.with_derivatives(th, second=True)
    Kp, dK = f.body_rate_matrix(th)
    eps = 1e-6
    for k in range(3):
        e = np.eye(3)[k] * eps
        assert np.abs((f.matrix(th + e) - f.matrix(th - e)) / (2 * eps) - dA[k]).max() < 1e-8
        dAp, dAm = f.with_derivatives(th + e)[1], f.with_derivatives(th - e)[1]
        for m in range(3):
            assert np.abs((dAp[m] - dAm[m]) / (2 * eps) - ddA[m, k]).max() < 1e-8
        Kpp, Kpm = f.body_rate_matrix(th + e)[0], f.body_rate_matrix(th - e)[0]
        assert np.abs((Kpp - Kpm) / (2 * eps) - dK[k]).max() < 1e-8
    W = A.T @ np.einsum("kij,k->ij", dA, thd)  # skew(w') = A^T A_dot
    assert np.allclose([W[2, 1], W[0, 2], W[1, 0]], Kp @ thd, atol=1e-14)
    assert np.allclose(A.T @ A, np.eye(3), atol=1e-14)


@pytest.mark.parametrize("seq", ["xyz", "zxy"])
def test_cardan_matrix_is_the_product_of_the_axis_rotations(seq):
    """A = R_a(t0) R_b(t1) R_c(t2) with the textbook rotations about x, y, z; and bit for
    bit the product of the value parts of ``rotations`` (which the derivatives use), real
    and complex (the contact's complex-step Jacobian)."""
    def axis_rotation(axis, t):
        c, s = np.cos(t), np.sin(t)
        return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
                "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
                "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]

    f = CardanFrame(seq)
    rng = np.random.default_rng(11)
    for th in rng.normal(size=(20, 3)) * 2.0:
        want = axis_rotation(seq[0], th[0]) @ axis_rotation(seq[1], th[1]) \
            @ axis_rotation(seq[2], th[2])
        assert np.abs(f.matrix(th) - want).max() < 1e-15
        for t in (th, th + 1e-30j * rng.normal(size=3)):
            R = f.rotations(t)
            assert np.array_equal(f.matrix(t), R[0][0] @ R[1][0] @ R[2][0])


@pytest.mark.parametrize("seq", ["xyz", "zxy"])
def test_cardan_frame_takes_a_batch_of_poses(seq):
    """Angles with leading axes (the complex-step directions of a Jacobian) give, pose by
    pose, A, its derivatives and K' of that pose alone; and the rigid body's batched
    complex-step Jacobian equals central differences of its residual."""
    f = CardanFrame(seq)
    rng = np.random.default_rng(5)
    th = rng.normal(size=(4, 2, 3)) + 1e-30j * rng.normal(size=(4, 2, 3))
    batch = [f.matrix(th), *f.with_derivatives(th, second=True), *f.with_derivatives(th)[:2],
             *f.body_rate_matrix(th)]
    for idx in np.ndindex(4, 2):
        one = [f.matrix(th[idx]), *f.with_derivatives(th[idx], second=True),
               *f.with_derivatives(th[idx])[:2], *f.body_rate_matrix(th[idx])]
        for b, o in zip(batch, one):
            assert b[idx].shape == o.shape
            assert np.abs(b[idx] - o).max() <= 1e-15
    body = RigidBody("hub", 40.0, [[3.0, 0.2, 0.0], [0.2, 5.0, 0.1], [0.0, 0.1, 4.0]],
                     angles=(0.3, -0.2, 0.5), seq=seq, torque=lambda t: np.array([1.0, -2.0, 0.5]))
    alpha = body.integrate(AlphaParameters(0.8))
    alpha.prepare(0.05)
    body.q[:] = body.q + rng.normal(size=6) * 0.01
    J = body.jacobian()
    eps = 1e-6
    for k in range(6):
        dq = np.eye(6)[k] * eps
        fd = (body.residual_of(body.q + dq) - body.residual_of(body.q - dq)).real / (2 * eps)
        assert np.abs(fd - J[:, k]).max() <= 1e-6 * np.abs(J).max()
    assert np.array_equal(body.jacobian([1, 4]), J[:, [1, 4]])


def test_rigid_body_refuses_bad_data():
    with pytest.raises(ValueError, match="mass"):
        RigidBody("b", -1.0, [1, 1, 1])
    with pytest.raises(ValueError, match="inertia"):
        RigidBody("b", 1.0, [1, -1, 1])
    with pytest.raises(ValueError, match="Cardan"):
        CardanFrame("xxy")


def test_clamp_to_fixed_body_reproduces_clamped_plate(verification):
    """All four edges clamped through Lagrange multipliers to a hub held fixed = Dirichlet."""
    a, q = 1.0, 1.0
    mat = PlateMaterial(E=1e9, nu=0.3, rho=1.0, thickness=0.01)
    plate = Plate(rectangle(MPI.COMM_WORLD, a, a, 8, 8), mat)
    hub = RigidBody("hub", 1.0, [1.0, 1.0, 1.0], position=(0.5, 0.5, -0.2), angles=(0.1, 0.2, 0.3))
    for k in range(6):
        hub.prescribe(k, lambda t, v=hub.q[k]: v)
    term = RigidBodyTerm(hub)
    edge = plate.vertices_where(lambda x: np.isclose(x[0], 0) | np.isclose(x[0], a)
                                | np.isclose(x[1], 0) | np.isclose(x[1], a))
    clamp = Clamp(plate, 0, edge, term)
    load = fem.Constant(plate.mesh, q)
    F = plate.elastic_residual() - load * ufl.TestFunction(plate.V)[2] * plate.dx
    system = MonolithicSystem([plate.r], [F], [], global_terms=[term, clamp])
    stats = solve_static(NewtonSolver(system, prefix="rftc_clamp_"), lambda s: None)
    assert stats.status == "completed"
    ref = verification.main("clamped-plate", nx=8, ny=8, q=q)["result"]["w_center"]
    from rftc_fem.probes import PlateProbes
    w = PlateProbes(plate.mesh, {"C": (0.5, 0.5)}, {"w": plate.r[2]}).values()
    w = MPI.COMM_WORLD.bcast(None if w is None else float(w[0]), root=0)
    assert abs(w / ref - 1.0) < 1e-8
    assert clamp.max_violation() < 1e-12


@pytest.fixture(scope="module")
def free_floating():
    """Hub + 8 m array, ρ∞ = 1, pushed by a force/torque pulse, then free for 1.5 s."""
    sc = hub_and_array(MPI.COMM_WORLD, TABLE1, nx=8, ny=1)
    t_pulse = 0.5

    def pulse(t):
        return np.sin(np.pi * t / t_pulse) ** 2 if t < t_pulse else 0.0

    sc.hub.force = lambda t: pulse(t) * np.array([20.0, -5.0, 40.0])
    sc.hub.torque = lambda t: pulse(t) * np.array([3.0, 8.0, -4.0])
    params = AlphaParameters(1.0)
    alpha = GeneralizedAlpha(sc.plate.r, params)
    ha = sc.hub.integrate(params)
    F = sc.plate.dynamic_residual(alpha.acceleration, alpha.velocity)
    system = MonolithicSystem([sc.plate.r], [F], [], global_terms=sc.terms)
    lin, ang = (list(map(compat.form, f)) for f in sc.plate.momentum_forms(alpha.v_function))
    energy = compat.form(sc.plate.kinetic_energy(alpha.v_function) + sc.plate.strain_energy())
    hist = []

    def after(t):
        p = np.array([compat.assemble_scalar(f) for f in lin]) + sc.hub.linear_momentum()
        L = np.array([compat.assemble_scalar(f) for f in ang]) + sc.hub.angular_momentum()
        e = compat.assemble_scalar(energy) + sc.hub.kinetic_energy()
        hist.append((t, p, L, e, sc.clamp.max_violation()))

    sim = Simulation(system, [alpha, ha], before_step=sc.hub.set_time, after_step=after)
    stats = sim.run(0.0, 2.0, 0.025)
    return stats, hist, t_pulse


def test_free_floating_run_completes(free_floating):
    stats, hist, _ = free_floating
    assert stats.status == "completed"


# After the pulse no external load acts: the momenta of hub + array are constant. rho_inf = 1
# (trapezoidal rule) conserves linear momentum exactly; angular momentum up to O(dt^2).
def test_linear_momentum_conserved(free_floating):
    _, hist, tp = free_floating
    ps = np.array([h[1] for h in hist if h[0] >= tp])
    assert np.linalg.norm(ps[0]) > 1.0
    assert np.abs(ps - ps[0]).max() < 1e-6 * np.linalg.norm(ps[0])


def test_angular_momentum_conserved(free_floating):
    _, hist, tp = free_floating
    Ls = np.array([h[2] for h in hist if h[0] >= tp])
    assert np.linalg.norm(Ls[0]) > 1.0
    assert np.abs(Ls - Ls[0]).max() < 1e-6 * np.linalg.norm(Ls[0])


def test_energy_bounded_after_pulse(free_floating):
    _, hist, tp = free_floating
    es = np.array([h[3] for h in hist if h[0] >= tp])
    assert np.abs(es - es[0]).max() < 1e-3 * es[0]


def test_constraint_residual_along_the_run(free_floating):
    _, hist, _ = free_floating
    assert max(h[4] for h in hist) < 1e-8


def _released_spin(dt: float):
    """Hub + 8 m array spun up about y_c by a prescribed Eq. (54) ramp (0.2 rad/s over
    1 s), released at 1.5 s, to 3 s; rho_inf = 1. Returns (t, L_y of hub + array, the angle's
    distance from the prescribed path, the released angle's error weight, the run's status)."""
    from forms.heat import ThermalMaterial
    from rftc_fem.spacecraft import maneuver_angle, satellite
    from rftc_fem.thermal import HeatModel, Sun

    def motion(t):
        return np.zeros(3), np.array([0.0, maneuver_angle(t, 100.0, 1.0, 0.2), 0.0])

    heat = HeatModel("rfc", ThermalMaterial(1.5, 921.0, 0.79, 0.79, 0.7, 0.7, 273.0), Sun(0.0))
    sat = satellite(MPI.COMM_WORLD, TABLE1, heat, 8.0, 1.0, 8, 1, rho_inf=1.0,
                    prescribed_motion=motion, release_at=1.5)
    hub, plate = sat.parts.hub, sat.parts.plate
    ang = [compat.form(f) for f in plate.momentum_forms(sat.alpha.v_function)[1]]
    hist = []

    def after(t):
        L = np.array([compat.assemble_scalar(f) for f in ang]) + hub.angular_momentum()
        hist.append((t, L[1], hub.q[4] - motion(t)[1][1], hub.alpha.weights[4]))

    sat.simulation.after_step.append(after)
    status = sat.simulation.run(0.0, 3.0, dt).status
    return (*(np.array(c) for c in zip(*hist)), status)


def test_released_rotation_conserves_angular_momentum():
    """Sec. 7.1.3's release: after the release time the hub turns freely about y_c while
    x_c, omega_x, omega_z stay held; none of the held coordinates' reactions has a moment
    about y_c through the hub's centre, so L_y of hub + array is conserved from then on, to
    the scheme's O(dt^2) (as in test_angular_momentum_conserved), while the prescription
    changed it before. The release step itself changes L_y by O(dt): the scheme's
    acceleration history still holds the prescribed one, so the last held reaction acts for
    about half a step (h (1 - gamma) of it). The released angle leaves the prescribed path,
    and its local-error weight (0 while held) becomes the scene's arm, the distance to the
    array's far corner (9 m along x, 0.5 m across)."""
    runs = {dt: _released_spin(dt) for dt in (0.025, 0.0125)}
    drift, jump = {}, {}
    for dt, (t, Ly, off_path, weight, status) in runs.items():
        assert status == "completed"
        held, free = t <= 1.5 + 1e-9, t > 1.5 + 1e-9
        assert np.abs(off_path[held]).max() < 1e-12 and np.abs(off_path[free]).max() > 1e-4
        assert np.all(weight[held] == 0.0) and np.allclose(weight[free], np.hypot(9.0, 0.5))
        spun = Ly[held][-1]
        assert spun > 10.0 and np.ptp(Ly[held]) > 0.5 * spun
        drift[dt] = np.abs(Ly[free] - Ly[free][0]).max() / spun
        jump[dt] = abs(Ly[free][0] - spun) / spun
    assert drift[0.025] < 1e-4 and 3.0 < drift[0.025] / drift[0.0125] < 5.0
    assert jump[0.025] < 1e-2 and 1.6 < jump[0.025] / jump[0.0125] < 2.5
