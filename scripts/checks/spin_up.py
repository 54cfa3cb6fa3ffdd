# # Spin-up of a flexible beam (Simo & Vu-Quoc 1986) as a plate strip on a prescribed hub
#
# J.C. Simo, L. Vu-Quoc, "On the dynamics of flexible beams under large overall motions -
# the plane case: Part II", J. Appl. Mech. 53 (1986) 855-863: a beam of L = 10 m,
# EI = 1.4e4 N m^2, EA = 2.8e7 N, rho A = 1.2 kg/m, clamped to a hub whose angular velocity
# rises smoothly to omega_s = 6 rad/s in t_s = 15 s (the first branch of Eq. 54) and then
# stays constant. omega_s is well above the beam's first bending frequency (3.8 rad/s): a
# linear floating-frame model, which misses the centrifugal stiffening, diverges; the
# absolute-coordinate plate, whose Green-Lagrange membrane strain carries the stiffening,
# stays bounded.
#
# The strip has width b and nu = 0, thickness h = sqrt(12 EI/EA), E = EA/(b h),
# rho = rhoA/(b h), so its bending stiffness D b = EI and mass per length rho h b = rhoA.
# The hub's six coordinates are prescribed (Cardan angles (0, theta(t), 0), theta in closed
# form) and the root edge is clamped to it with Lagrange multipliers (joints.Clamp).
#
# ```
# python scripts/checks/spin_up.py --nx 10 --dt 0.01 --t-end 30
# ```
#
# Probes: tip.w / tip.u (transverse / axial displacement of the tip in the hub frame, Eq. 53),
# hub.wy (angular velocity), clamp.residual; plot `tip.png`.
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from mpi4py import MPI

from forms.plate import PlateMaterial
from rftc_fem import cli
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.joints import Clamp, RigidBodyTerm
from rftc_fem.plate import Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.rigid import RigidBody
from rftc_fem.runner import Plot, SceneOutput, Stepping, run_scene
from rftc_fem.simulation import Simulation
from rftc_fem.spacecraft import deflection_in_body_frame, maneuver_angle, maneuver_rate

# Simo & Vu-Quoc (1986) data
LENGTH, EI, EA, RHO_A = 10.0, 1.4e4, 2.8e7, 1.2
OMEGA_S, T_S = 6.0, 15.0


def strip_material(width: float) -> PlateMaterial:
    """Plate data with D b = EI, E h b = EA, rho h b = rhoA and nu = 0."""
    if not width > 0:
        raise ValueError(f"width must be positive, got {width!r}")
    h = np.sqrt(12.0 * EI / EA)
    return PlateMaterial(E=EA / (width * h), nu=0.0, rho=RHO_A / (width * h), thickness=h)


def spin_angle(t: float) -> float:
    """theta(t) = int_0^t omega, omega of Eq. (54)'s first branch, then constant."""
    return maneuver_angle(t, t_b=np.inf, t_s=T_S, omega_s=OMEGA_S)


def spin_rate(t: float) -> float:
    """omega(t) of Eq. (54)'s first branch, then omega_s."""
    return maneuver_rate(t, t_b=np.inf, t_s=T_S, omega_s=OMEGA_S)


def run(out: Path, nx: int = 10, width: float = 0.5, dt: float = 0.01, t_end: float = 30.0,
        rho_inf: float = 0.8, progress: bool = True, write_every: int = 10,
        args: argparse.Namespace | None = None) -> dict:
    """Run the spin-up; probes.csv holds the tip displacement in the rotating frame;
    ``args``: the command line (checkpoint and restart)."""
    comm = MPI.COMM_WORLD
    plate = Plate(rectangle(comm, LENGTH, width, nx, 1), strip_material(width), name="beam")
    hub = RigidBody("hub", 1.0, [1.0, 1.0, 1.0])
    for k in range(6):
        hub.prescribe(k, (lambda t: spin_angle(t)) if k == 4 else (lambda t: 0.0))
    term = RigidBodyTerm(hub)
    clamp = Clamp(plate, 0, plate.vertices_where(lambda x: np.isclose(x[0], 0.0)), term)
    params = AlphaParameters(rho_inf)
    alpha = GeneralizedAlpha(plate.r, params)
    system = MonolithicSystem([plate.r], [plate.dynamic_residual(alpha.acceleration,
                                                                 alpha.velocity)],
                              [], global_terms=[term, clamp])
    # starts from rest with omega = d omega/dt = 0: the zero initial acceleration is consistent
    sim = Simulation(system, [alpha, hub.integrate(params)], before_step=hub.set_time)
    hub.set_time(0.0)
    X_tip = np.array([LENGTH, 0.5 * width, 0.0])
    probes = PlateProbes(plate.mesh, {"tip": tuple(X_tip[:2])},
                         {"x": plate.r[0], "y": plate.r[1], "z": plate.r[2]})

    def sample():
        vals = probes.values()
        res = clamp.max_violation()
        if vals is None:
            return None
        u = deflection_in_body_frame(hub, vals, X_tip)
        return {"tip.w": u[2], "tip.u": u[0], "hub.wy": hub.angular_velocity()[1],
                "omega_prescribed": spin_rate(hub.t), "clamp.residual": res}

    output = SceneOutput(
        ["tip.w", "tip.u", "hub.wy", "omega_prescribed", "clamp.residual"], sample,
        plates=[plate], switches={"nx": nx, "width": width, "rho_inf": rho_inf},
        plots=[Plot("tip.png", ["tip.w", "tip.u", "hub.wy"], "Spin-up (Simo & Vu-Quoc 1986)",
                    ["tip w, hub frame (m)", "tip u, hub frame (m)", "omega (rad/s)"])])
    return run_scene("spin_up", sim, output, out, Stepping(t_end, dt), system.size,
                     write_every=write_every, progress=progress, args=args).summary


def from_command_line() -> dict:
    """Parse the command line (rftc_fem.cli) and run the spin-up."""
    p = cli.parser("Spin-up of a flexible beam (Simo & Vu-Quoc 1986) as a plate strip",
                   "spin_up", t_end=30.0, dt=0.01)
    p.add_argument("--nx", type=cli.count, default=10, help="elements along the beam")
    p.add_argument("--width", type=cli.positive, default=0.5, help="strip width b (m)")
    p.add_argument("--rho-inf", type=cli.unit_interval, default=0.8)
    p.add_argument("--write-every", type=cli.count, default=10, help="XDMF every N steps")
    args = cli.parse(p, quick=dict(t_end=16.0, dt=0.02, nx=6))
    s = run(Path(args.out), args.nx, args.width, args.dt, args.t_end, args.rho_inf,
            not args.no_progress, args.write_every, args)
    if MPI.COMM_WORLD.rank == 0:
        print(f"spin_up: {s['status']}, {s['steps']} steps, {s['wall_time_s']:.1f} s")
    return s


if __name__ == "__main__":
    cli.main(from_command_line)
