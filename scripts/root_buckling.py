# # Thermal buckling at the clamped root of the Sec. 6.2 cantilever (why Fig. 10's models part)
#
# The cantilever of Sec. 6.2 (4 m x 2 m x 0.01 m, Sec. 6.1 material) is clamped along x = 0:
# all of r, r_x, r_y, r_xy held, so the root edge cannot expand sideways while the heated
# plate does. With q+ = 1067 W/m^2 on the upper face and no emission, the mid-surface
# temperature grows without bound, dT0/dt = q+/(rho c h) = 3.15 K/s, and the membrane near
# the root is squeezed along y by about E alpha T0. A linear plate model does not feel that
# membrane force in bending; the nonlinear one (Eq. 6) does, and buckles where it is
# compressed once T0 passes a critical value.
#
# This script computes that critical temperature as a linear buckling (eigenvalue) problem of
# the nonlinear plate: the flat pre-buckling state r_1 at T0 = 1 K (in-plane only, solved by
# Newton), the tangent stiffness K(r_1, T0 = 1) = K_0 + K_sigma (the membrane prestress
# scales with T0 in the flat state), and the smallest T with det(K_0 + T K_sigma) = 0:
#
#     K_0 phi = T_cr (K_0 - K(r_1, 1)) phi,     t_cr = T_cr rho c h / q+
#
# `scripts/paper.py` puts t_cr beside the time at which the nonlinear and linear deflections
# of P part (claim 6.2-a).
#
# ```
# python scripts/root_buckling.py             # 8 x 4 mesh (the cantilever script's default)
# python scripts/root_buckling.py --nx 16 --ny 8
# ```
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import scipy.linalg
import ufl
from dolfinx import fem
from mpi4py import MPI

from forms.plate import PlateMaterial
from rftc_fem import cli, compat, io
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.newton import NewtonSolver
from rftc_fem.plate import Plate, rectangle
from rftc_fem.tables import SEC6_PLATE

# Sec. 6.1 plate and material (the cantilever of Sec. 6.2 uses the same)
L, B, H, RHO, E, NU, ALPHA, C = (SEC6_PLATE[k] for k in ("length", "width", "thickness", "rho",
                                                          "E", "nu", "alpha", "specific_heat"))


def critical_temperature(length: float, width: float, nx: int, ny: int,
                         supports: list[tuple[Callable, tuple[str, ...]]]) -> tuple[float, np.ndarray]:
    """(T_cr in K, the buckling mode) of a plate of the Sec. 6.1 material held by
    ``supports`` = [(vertex marker, ANCF slots held)], under a uniform temperature rise T0."""
    comm = MPI.COMM_SELF
    plate = Plate(rectangle(comm, length, width, nx, ny),
                  PlateMaterial(E=E, nu=NU, rho=RHO, thickness=H, alpha_x=ALPHA, alpha_y=ALPHA))
    T0 = fem.Constant(plate.mesh, 0.0)
    dr = ufl.TestFunction(plate.V)
    F = ufl.derivative(plate.strain_energy_density(plate.r, T0, 0.0) * plate.dx, plate.r, dr)
    held = [(plate.vertices_where(m), slots) for m, slots in supports]
    bcs = [plate.fix(v, slots) for v, slots in held]
    Kform = compat.form(ufl.derivative(F, plate.r, ufl.TrialFunction(plate.V)))

    def stiffness() -> np.ndarray:
        A = compat.assemble_matrix(Kform, bcs)
        return A.convert("dense").getDenseArray().copy()

    K0 = stiffness()                                  # flat, T0 = 0
    T0.value = 1.0
    rep = NewtonSolver(MonolithicSystem([plate.r], [F], bcs)).solve()
    if not rep.converged:
        raise RuntimeError(f"pre-buckling state at T0 = 1 K: Newton {rep.reason}")
    K1 = stiffness()
    fixed = np.zeros(len(K0), dtype=bool)
    for v, slots in held:
        fixed[(3 * plate.dofs(v, slots)[:, None] + np.arange(3)).ravel()] = True
    free = ~fixed
    A, Bm = K0[np.ix_(free, free)], (K0 - K1)[np.ix_(free, free)]
    lam, vec = scipy.linalg.eig(A, Bm)
    ok = np.isfinite(lam) & (np.abs(lam.imag) < 1e-8 * np.abs(lam)) & (lam.real > 0)
    k = int(np.argmin(np.where(ok, lam.real, np.inf)))
    return float(lam[k].real), vec[:, k].real


def root_clamp() -> list[tuple[Callable, tuple[str, ...]]]:
    """The Sec. 6.2 cantilever's support: r, r_x, r_y, r_xy held along x = 0."""
    return [(lambda x: np.isclose(x[0], 0.0), ("r", "r_x", "r_y", "r_xy"))]


def from_command_line() -> dict:
    """Parse the command line (rftc_fem.cli), compute T_cr and write summary.json."""
    p = cli.parser("Thermal buckling temperature at the clamped root of the Sec. 6.2 "
                   "cantilever", "root_buckling")
    p.add_argument("--nx", type=cli.count, default=8, help="elements along the length")
    p.add_argument("--ny", type=cli.count, default=4, help="elements across the width")
    p.add_argument("--q-t", type=cli.positive, default=1067.0,
                   help="q+ on the upper face (W/m^2)")
    a = cli.parse(p, quick=dict(nx=4, ny=2))
    T_cr, _ = critical_temperature(L, B, a.nx, a.ny, root_clamp())
    rate = a.q_t / (RHO * C * H)                      # dT0/dt with no emission (K/s)
    summary = {"scene": "root_buckling", "status": "completed", "nx": a.nx, "ny": a.ny,
               "T_cr_K": T_cr, "dT0_dt_K_per_s": rate, "t_cr_s": T_cr / rate,
               "membrane_stress_per_K_Pa": E * ALPHA / (1 - NU)}
    io.write_summary(Path(a.out) / "summary.json", summary)
    if MPI.COMM_WORLD.rank == 0:
        print(f"root buckling ({a.nx}x{a.ny}): T_cr = {T_cr:.4g} K, reached at t = "
              f"{T_cr / rate:.4g} s (dT0/dt = {rate:.4g} K/s)")
    return summary


if __name__ == "__main__":
    cli.main(from_command_line)
