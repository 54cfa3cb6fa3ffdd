"""Contact scenes shared by tests/test_contact.py and its MPI run (``python contact_case.py
incline|drop`` prints a JSON summary on rank 0).

Plates are 0.5 m x 0.5 m aluminium sheets (rho h = 5.4 kg/m^2) on a rigid plane or on each
other; penalties in N/m^3 as in the paper (Sec. 7.2: 1e5).
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from forms.contact import ContactLaw
from forms.plate import PlateMaterial
from rftc_fem import compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.contact import Contact, ContactPair, RigidSurface
from rftc_fem.elements import hermite_interpolate
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.joints import RigidBodyTerm
from rftc_fem.plate import Plate, rectangle
from rftc_fem.rigid import RigidBody
from rftc_fem.simulation import Simulation

MAT = PlateMaterial(E=7e10, nu=0.3, rho=2700.0, thickness=0.002)
G = 9.81
SIDE = 0.5
EPS = 1e5


def fixed_body(name: str, angles=(0.0, 0.0, 0.0)) -> RigidBodyTerm:
    """A rigid body with all 6 coordinates prescribed (a fixed ground)."""
    body = RigidBody(name, 1.0, [1.0, 1.0, 1.0], angles=angles)
    for k in range(6):
        body.prescribe(k, lambda t, v=body.q[k]: v)
    return RigidBodyTerm(body)


def set_velocity(plate: Plate, v) -> np.ndarray:
    """BFS coordinates of a uniform velocity v (values v, slopes 0)."""
    f = fem.Function(plate.V)
    hermite_interpolate(f, plate.frame, lambda X: ufl.as_vector([float(c) for c in v]))
    return f.x.array.copy()


class Recorder:
    """Wraps a Simulation's Newton solve to keep every report."""

    def __init__(self, sim: Simulation) -> None:
        self.reports = []
        self._solve = sim.newton.solve
        sim.newton.solve = self.solve

    def solve(self):
        rep = self._solve()
        self.reports.append(rep)
        return rep


def incline(tan_theta: float, mu_s: float, mu_d: float | None = None, t_end: float = 0.2,
            dt: float = 0.005, nx: int = 2, lateral_velocity: float = 0.0,
            rho_inf: float = 0.8, spring=None, newton_options=None, ramp: float = 0.0,
            prefix: str = "rftc_contact_"):
    """A plate resting (at its static penetration) on a plane inclined at theta about y.

    ``spring`` = (k, V): a distributed spring of total stiffness k pulls the plate along x
    towards the point V t (stick-slip). ``ramp`` > 0: gravity is raised smoothly over that
    time from a plate just touching the plane (a quasi-static start, no overshoot of the
    friction force). Returns (history dict, contact, recorder).
    """
    comm = MPI.COMM_WORLD
    th = float(np.arctan(tan_theta))
    ground = fixed_body("ground", angles=(0.0, th, 0.0))
    A = ground.body.rotation()
    h = MAT.thickness
    delta = 0.0 if ramp else MAT.rho * h * G * np.cos(th) / EPS
    Au = ufl.as_matrix(A.tolist())
    plate = Plate(rectangle(comm, SIDE, SIDE, nx, nx), MAT, name="plate",
                  initial=lambda X: ufl.dot(Au, ufl.as_vector([X[0], X[1], h / 2 - delta])))
    law = ContactLaw(EPS, EPS, mu_s, mu_d)
    contact = Contact([plate, RigidSurface.plane(ground)], [ContactPair("plate", "ground", law)])
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(rho_inf))
    if lateral_velocity:
        alpha.set_initial(velocity=set_velocity(plate, lateral_velocity * A[:, 1]))
    g_factor = fem.Constant(plate.mesh, 0.0 if ramp else 1.0)
    F = plate.dynamic_residual(alpha.acceleration, alpha.velocity,
                               gravity=g_factor * ufl.as_vector([0.0, 0.0, -G]))
    drive = fem.Constant(plate.mesh, 0.0)
    if spring is not None:
        k, V = spring
        dr = ufl.TestFunction(plate.V)
        F -= k / SIDE**2 * (drive - (plate.r[0] - plate.R[0])) * dr[0] * plate.dx
    system = MonolithicSystem([plate.r], [F], [], global_terms=[ground, contact])
    lin = [compat.form(f) for f in plate.momentum_forms(alpha.v_function)[0]]
    pos = [compat.form((plate.r[i] - plate.R[i]) * plate.dx) for i in range(3)]
    mass = MAT.rho * h * SIDE**2
    hist = {k: [] for k in ("t", "v_slope", "s_slope", "normal", "tangential", "slipping",
                            "min_gap", "spring", "v_y")}

    def before(t):
        if ramp:
            g_factor.value = 0.5 * (1.0 - np.cos(np.pi * t / ramp)) if t < ramp else 1.0
        if spring is not None:
            drive.value = spring[1] * t

    def after(t):
        v = np.array([compat.assemble_scalar(f) for f in lin]) / mass
        u = np.array([compat.assemble_scalar(f) for f in pos]) / SIDE**2
        s = contact.summary()
        hist["t"].append(t)
        hist["v_slope"].append(float(v @ A[:, 0]))
        hist["v_y"].append(float(v @ A[:, 1]))
        hist["s_slope"].append(float(u @ A[:, 0]))
        hist["normal"].append(float(s["normal_force"] @ A[:, 2]))
        hist["tangential"].append(float(np.linalg.norm(s["tangential_force"])))
        hist["slipping"].append(s["slipping"])
        hist["min_gap"].append(s["min_gap"])
        if spring is not None:
            hist["spring"].append(spring[0] * (spring[1] * t - u[0]))

    sim = Simulation(system, [alpha, contact], before_step=before, after_step=after,
                     prefix=prefix, newton_options=newton_options)
    rec = Recorder(sim)
    stats = sim.run(0.0, t_end, dt)
    hist = {k: np.array(v) for k, v in hist.items()}
    hist["status"] = stats.status
    hist["theta"] = th
    hist["mass"] = mass
    return hist, contact, rec


def drop(t_end: float = 0.05, dt: float = 5e-4, nx: int = 2, v0: float = 0.1,
         gap0: float = 1e-3, pattern: str = "proximity", step_limit: bool = True):
    """A plate moving down at v0 onto an equal plate at rest, frictionless, rho_inf = 1,
    no gravity, ``pattern`` of the contact matrix, ``step_limit``: Contact's omega_N h <= 1
    when points open or close (off: every step is dt). Returns the history dict (with the
    system and the contact term under "system", "contact")."""
    comm = MPI.COMM_WORLD
    h = MAT.thickness
    lower = Plate(rectangle(comm, SIDE, SIDE, nx, nx), MAT, name="lower")
    upper = Plate(rectangle(comm, SIDE, SIDE, nx, nx), MAT, name="upper",
                  initial=lambda X: ufl.as_vector([X[0], X[1], h + gap0]))
    law = ContactLaw(EPS, EPS, 0.0)
    contact = Contact([lower, upper], [ContactPair("upper", "lower", law)], pattern=pattern)
    if not step_limit:
        contact.omega_dt_max = np.inf
    params = AlphaParameters(1.0)
    al, au = GeneralizedAlpha(lower.r, params), GeneralizedAlpha(upper.r, params)
    au.set_initial(velocity=set_velocity(upper, (0.0, 0.0, -v0)))
    F = [lower.dynamic_residual(al.acceleration, al.velocity),
         upper.dynamic_residual(au.acceleration, au.velocity)]
    system = MonolithicSystem([lower.r, upper.r], F, [], global_terms=[contact])
    lin = [[compat.form(f) for f in p.momentum_forms(a.v_function)[0]]
           for p, a in ((lower, al), (upper, au))]
    mass = MAT.rho * h * SIDE**2
    hist = {k: [] for k in ("t", "p", "v_lower", "v_upper", "min_gap", "active")}

    def after(t):
        p = [np.array([compat.assemble_scalar(f) for f in ff]) for ff in lin]
        s = contact.summary()
        hist["t"].append(t)
        hist["p"].append(p[0] + p[1])
        hist["v_lower"].append(p[0][2] / mass)
        hist["v_upper"].append(p[1][2] / mass)
        hist["min_gap"].append(s["min_gap"])
        hist["active"].append(s["active"])

    sim = Simulation(system, [al, au, contact], after_step=after, prefix="rftc_drop_")
    stats = sim.run(0.0, t_end, dt)
    hist = {k: np.array(v) for k, v in hist.items()}
    hist["status"] = stats.status
    hist["mass"] = mass
    hist["system"], hist["contact"] = system, contact
    return hist


def main() -> None:
    ap = argparse.ArgumentParser(formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("case", choices=["incline", "drop"])
    ap.add_argument("--nx", type=int, default=4)
    args, _ = ap.parse_known_args()
    if args.case == "incline":
        hist, _, rec = incline(0.5, 0.3, nx=args.nx, t_end=0.05, lateral_velocity=0.05)
        out = {"status": hist["status"], "s_slope": hist["s_slope"][-1],
               "v_slope": hist["v_slope"][-1], "v_y": hist["v_y"][-1],
               "tangential": hist["tangential"][-1],
               "iterations": [r.iterations for r in rec.reports]}
    else:
        hist = drop(nx=args.nx, t_end=0.02, dt=1e-3)
        out = {"status": hist["status"], "v_upper": hist["v_upper"][-1],
               "v_lower": hist["v_lower"][-1], "min_gap": float(hist["min_gap"].min())}
    if MPI.COMM_WORLD.rank == 0:
        print("RESULT " + json.dumps(out))


if __name__ == "__main__":
    main()
