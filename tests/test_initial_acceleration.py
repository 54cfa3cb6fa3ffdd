"""Consistent initial accelerations of a constrained system that starts in motion
(Simulation.initial_accelerations), against closed forms."""
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from forms.plate import PlateMaterial
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.elements import hermite_interpolate
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.joints import Clamp, RigidBodyTerm
from rftc_fem.plate import Plate, rectangle
from rftc_fem.rigid import RigidBody
from rftc_fem.simulation import Simulation

OMEGA, ALPHA = 3.0, 0.7   # hub rate (rad/s) and angular acceleration (rad/s^2) at t0
MAT = PlateMaterial(E=7e10, nu=0.3, rho=2700.0, thickness=0.002)


def spinning_plate(clamp_all: bool):
    """Plate [0.5, 1.5] x [0, 0.5] in the hub's x-y plane, clamped to a hub whose angle about
    z is prescribed as theta(t) = OMEGA t + ALPHA t^2 / 2; every nodal vector d moves with
    qd_0 = OMEGA e_z x d (rigid rotation, undeformed)."""
    msh = rectangle(MPI.COMM_WORLD, 1.0, 0.5, 4, 2)
    plate = Plate(msh, MAT, initial=lambda X: ufl.as_vector([X[0] + 0.5, X[1], 0.0]))
    hub = RigidBody("hub", 10.0, [1.0, 1.0, 1.0])
    for k in range(5):
        hub.prescribe(k, lambda t: 0.0)
    hub.prescribe(5, lambda t: OMEGA * t + 0.5 * ALPHA * t * t)
    term = RigidBodyTerm(hub)
    where = (lambda x: np.full(x.shape[1], True)) if clamp_all else \
        (lambda x: np.isclose(x[0], 0.0))
    clamp = Clamp(plate, 0, plate.vertices_where(where), term)
    params = AlphaParameters(0.8)
    alpha = GeneralizedAlpha(plate.r, params)
    system = MonolithicSystem([plate.r], [plate.dynamic_residual(alpha.acceleration,
                                                                 alpha.velocity)],
                              [], global_terms=[term, clamp])
    hub_alpha = hub.integrate(params)
    v = fem.Function(plate.V)
    hermite_interpolate(v, plate.frame, lambda X: ufl.as_vector([-OMEGA * X[1],
                                                                 OMEGA * (X[0] + 0.5), 0.0]))
    alpha.set_initial(velocity=v.x.array.copy())
    hub_alpha.set_initial(velocity=np.array([0, 0, 0, 0, 0, OMEGA], float))
    sim = Simulation(system, [alpha, hub_alpha], before_step=hub.set_time)
    hub.set_time(0.0)
    return plate, alpha, hub_alpha, clamp, sim


def test_clamped_spinning_plate_centripetal():
    """Every nodal vector d (position about the axis, slopes) of a plate clamped entirely
    to a spinning, accelerating hub: qdd_0 = -OMEGA^2 (d_x, d_y, 0) + ALPHA e_z x d."""
    plate, alpha, hub_alpha, clamp, sim = spinning_plate(clamp_all=True)
    sim.initial_accelerations(0.0)
    d = plate.r.x.array.reshape(-1, 3)
    expected = np.column_stack([-OMEGA**2 * d[:, 0] - ALPHA * d[:, 1],
                                -OMEGA**2 * d[:, 1] + ALPHA * d[:, 0], np.zeros(len(d))])
    acc = alpha.acc_n.reshape(-1, 3)
    scale = OMEGA**2 * 1.5
    assert np.abs(acc - expected).max() < 1e-6 * scale
    assert np.abs(alpha.a_n - alpha.acc_n).max() == 0.0
    np.testing.assert_allclose(hub_alpha.acc_n, [0, 0, 0, 0, 0, ALPHA], atol=1e-6 * ALPHA)
    # lambda_0 carries the whole inertia: the position rows read M qdd_0 + s lambda_0 = 0, and
    # their sum is the resultant int rho h qdd dA = m a_c of the centroid (1, 0.25)
    mass = MAT.rho * MAT.thickness * 0.5
    x_c, y_c = 1.0, 0.25
    a_c = np.array([-OMEGA**2 * x_c - ALPHA * y_c, -OMEGA**2 * y_c + ALPHA * x_c, 0.0])
    lam = clamp.lam[clamp.start:clamp.start + len(clamp.dofs)]
    force = np.zeros(3)
    np.add.at(force, clamp.comp, clamp.scale * lam * clamp.is_pos)
    force = MPI.COMM_WORLD.allreduce(force, op=MPI.SUM)
    np.testing.assert_allclose(force, -mass * a_c, rtol=1e-6, atol=1e-9)


def test_first_step_from_consistent_start():
    """Root-clamped plate on the spinning hub: the clamped nodes get the hub's closed-form
    acceleration (the free nodes, unloaded at t0, only what the consistent mass couples to
    them), and the first generalized-alpha step from that start converges with the clamp
    held to round-off."""
    plate, alpha, hub_alpha, clamp, sim = spinning_plate(clamp_all=False)
    sim.initial_accelerations(0.0)
    d = plate.r.x.array.reshape(-1, 3)
    rows = clamp.dofs[clamp.is_pos > 0].reshape(-1, 3)[:, 0] // 3
    acc = alpha.acc_n.reshape(-1, 3)[rows]
    np.testing.assert_allclose(acc[:, 0], -OMEGA**2 * d[rows, 0] - ALPHA * d[rows, 1],
                               rtol=1e-6, atol=1e-9)
    st = sim.run(0.0, 1e-3, 1e-3)
    assert st.status == "completed" and st.rejected_steps == 0
    assert clamp.max_violation() < 1e-10
