# # A heavy cantilever plate released under gravity (paper Sec. 2, Eqs. 1-17, 56-65)
#
# The plate of the paper's Sec. 6 (4 m x 2 m x 0.01 m, E = 1.93 GPa, rho = 36.8 kg/m^3) is
# clamped along x = 0, held flat, and released at t = 0 under gravity g = 9.81 m/s^2 along
# -z. Its static tip deflection q L^4 / (8 D) = 0.65 m is 16 % of its length, so the swing
# is geometrically nonlinear: the ANCF Kirchhoff plate (Green-Lagrange membrane strain and
# curvature, Eq. 6) integrated by generalized-alpha with one Newton solve per step.
#
# ```
# python scripts/checks/heavy_cantilever.py          # writes results/heavy_cantilever/
# mpirun -n 2 python scripts/checks/heavy_cantilever.py --nx 16 --ny 8 -rftc_snes_monitor
# ```
#
# Outputs (README, "What a run writes"): probes.csv (P.x, P.z, P.w at the free corner P, energy),
# summary.json, fields.xdmf (displacement for ParaView's Warp By Vector, von Mises stress),
# heavy_cantilever.png. The script ends by checking the energy balance K + U - W_g, which
# generalized-alpha with rho_inf = 1 conserves and with rho_inf < 1 only dissipates.
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import ufl
from mpi4py import MPI

from forms.plate import PlateMaterial
from rftc_fem import cli, compat
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.plate import Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.runner import Plot, SceneOutput, Stepping, run_scene
from rftc_fem.simulation import Simulation


def main(out: Path = Path("results/heavy_cantilever"), t_end: float = 4.0, dt: float = 0.02,
         nx: int = 16, ny: int = 8, rho_inf: float = 0.6, g: float = 9.81,
         progress: bool = True, args: argparse.Namespace | None = None) -> dict:
    """Run the heavy-cantilever scene; return the summary; ``args``: the command line
    (checkpoint and restart)."""
    comm = MPI.COMM_WORLD
    L, W = 4.0, 2.0
    mat = PlateMaterial(E=1.93e9, nu=0.3, rho=36.8, thickness=0.01)
    plate = Plate(rectangle(comm, L, W, nx, ny), mat, name="plate")
    clamp = plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))
    gravity = ufl.as_vector([0.0, 0.0, -g])

    # ## Equations of motion (Eq. 17) at t_{n+1}, generalized-alpha (Eqs. 56-65)
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(rho_inf))
    F = plate.dynamic_residual(alpha.acceleration, alpha.velocity, gravity=gravity)
    system = MonolithicSystem([plate.r], [F], [clamp])
    alpha.set_initial(acceleration=plate.initial_acceleration([clamp], gravity))  # from rest
    sim = Simulation(system, [alpha])

    # ## Probes and the energy balance
    m = mat
    potential = -m.rho * m.thickness * ufl.dot(gravity, plate.r) * plate.dx
    energy = compat.form(plate.kinetic_energy(alpha.v_function) + plate.strain_energy() + potential)
    probes = PlateProbes(plate.mesh, {"P": (L, W)},
                         {"x": plate.r[0], "z": plate.r[2], "w": plate.r[2] - plate.R[2]})
    e0 = compat.assemble_scalar(energy)

    def sample():
        vals = probes.sample()
        e = compat.assemble_scalar(energy)
        return None if vals is None else {**vals, "energy_change": e - e0}

    output = SceneOutput(
        probe_names=[*probes.names, "energy_change"], sample=sample, plates=[plate],
        plots=[Plot("heavy_cantilever.png", ["P.w", "P.x", "energy_change"], "Heavy cantilever plate",
                    ["P.w (m)", "P.x (m)", "E - E0 (J)"])],
        switches={"model": "nonlinear ANCF plate", "rho_inf": rho_inf, "nx": nx, "ny": ny,
                  "gravity": g})
    summary = run_scene("heavy_cantilever", sim, output, out, Stepping(t_end, dt), system.size,
                        write_every=5, progress=progress, args=args).summary

    # ## Check: static deflection scale and energy balance
    q = m.rho * m.thickness * g
    w_static = q * L**4 / (8.0 * m.E * m.thickness**3 / 12.0)  # beam formula, nu = 0
    scale = m.rho * m.thickness * g * L * W * w_static
    drift = (compat.assemble_scalar(energy) - e0) / scale
    if comm.rank == 0:
        print(f"heavy_cantilever: {summary['status']}, {summary['steps']} steps, "
              f"{summary['newton_iterations']} Newton iterations, {summary['wall_time_s']:.1f} s")
        print(f"energy change / (m g w_static) = {drift:.3e}  "
              f"(rho_inf = {rho_inf}: {'conserved' if rho_inf == 1 else 'dissipated'} expected)")
    summary["energy_change_relative"] = drift
    return summary


def from_command_line() -> dict:
    """Parse the command line (rftc_fem.cli) and run."""
    p = cli.parser("Heavy cantilever plate released under gravity", "heavy_cantilever", t_end=4.0, dt=0.02)
    p.add_argument("--nx", type=cli.count, default=16, help="elements along the length")
    p.add_argument("--ny", type=cli.count, default=8, help="elements across the width")
    p.add_argument("--rho-inf", type=cli.unit_interval, default=0.6,
                   help="generalized-alpha rho_inf")
    args = cli.parse(p, quick=dict(nx=8, ny=4, t_end=0.4))
    return main(out=args.out, t_end=args.t_end, dt=args.dt, nx=args.nx, ny=args.ny,
                rho_inf=args.rho_inf, progress=not args.no_progress, args=args)


if __name__ == "__main__":
    cli.main(from_command_line)
