# # The LU package: MUMPS against PETSc's own LU on a plate's Newton matrix (issue 14)
#
# The Newton matrix of one generalized-alpha step of a clamped strip (Table 1 aluminium of
# the Exudyn benchmark, 1 m x 0.25 m; nx x nx/4 cells; from 32 x 8 on 1 m x 0.5 m with
# nx x nx/2 cells), the same matrix for both packages. Per package: the best of three
# numerical factorizations (after the symbolic one) and the mean of 20 back solves, and the
# relative residual ||A x - b|| / ||b|| of the solve. The Newton strategy of
# rftc_fem/newton.py picks PETSc's LU where a run's cost is in its back solves (the
# Jacobian kept across steps, one rank, no multipliers); this table is why.
#
# ```
# python scripts/bench/bench_lu.py            # 120 to 25 740 unknowns, table + CSV
# python scripts/bench/bench_lu.py --quick    # up to 1020 unknowns
# ```
from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from forms.plate import PlateMaterial
from rftc_fem import cli
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.plate import Plate, rectangle

ALUMINIUM = PlateMaterial(E=70e9, nu=0.0, rho=2700.0, thickness=0.01, damping=0.0)
PACKAGES = ("mumps", "petsc")
# (nx, ny, width): the strip of the Exudyn benchmark, then wider plates
MESHES = ((4, 1, 0.25), (8, 2, 0.25), (16, 4, 0.25), (24, 6, 0.25), (32, 16, 0.5),
          (64, 32, 0.5))


def newton_matrix(nx: int, ny: int, width: float) -> MonolithicSystem:
    """The clamped plate's generalized-alpha system (step 1 ms) with its Jacobian assembled."""
    p = Plate(rectangle(MPI.COMM_WORLD, 1.0, width, nx, ny), ALUMINIUM)
    bcs = [p.fix(p.vertices_where(lambda x: np.isclose(x[0], 0.0)))]
    alpha = GeneralizedAlpha(p.r, AlphaParameters(0.9))
    alpha.prepare(1e-3)
    system = MonolithicSystem([p.r], [p.dynamic_residual(alpha.acceleration,
                                                         alpha.velocity)], bcs)
    system.apply_bcs()
    system.gather(system.x)
    system.jacobian(None, system.x, system.A, system.A)
    return system


def time_package(system: MonolithicSystem, package: str, solves: int = 20) -> dict:
    """Best of three factorizations and the mean back solve (ms), and the solve's residual."""
    A = system.A
    ksp = PETSc.KSP().create(A.getComm())
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("lu")
    pc.setFactorSolverType(package)
    ksp.setOperators(A)
    b = A.createVecLeft()
    b.setRandom()
    x = b.duplicate()
    ksp.setUp()                                      # symbolic factorization
    factor, solve = [], []
    for _ in range(3):
        system.jacobian(None, system.x, A, A)        # new values: a numerical refactor
        ksp.setOperators(A)
        t = time.perf_counter()
        ksp.setUp()
        factor.append(time.perf_counter() - t)
        t = time.perf_counter()
        for _ in range(solves):
            ksp.solve(b, x)
        solve.append((time.perf_counter() - t) / solves)
    r = b.duplicate()
    A.mult(x, r)
    r.axpy(-1.0, b)
    out = {"factor_ms": 1e3 * min(factor), "solve_ms": 1e3 * min(solve),
           "residual": r.norm() / b.norm()}
    ksp.destroy()
    return out


def main() -> None:
    p = cli.parser("MUMPS against PETSc's LU on a plate's Newton matrix", "bench_lu",
                   run_directory=False)
    args = cli.parse(p, quick={})
    if MPI.COMM_WORLD.size > 1:
        p.error("run serially: PETSc's own LU is a one-rank factorization")
    meshes = MESHES[:3] if args.quick else MESHES
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for nx, ny, width in meshes:
        system = newton_matrix(nx, ny, width)
        for package in PACKAGES:
            rows.append({"nx": nx, "ny": ny, "unknowns": system.size, "package": package,
                         **time_package(system, package)})
    with open(out / "bench_lu.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("| unknowns | MUMPS factor (ms) | PETSc factor (ms) | MUMPS solve (ms) | "
          "PETSc solve (ms) | factor MUMPS/PETSc | solve MUMPS/PETSc | residuals |")
    print("|---|---|---|---|---|---|---|---|")
    for m, q in zip(rows[::2], rows[1::2]):
        print(f"| {m['unknowns']} | {m['factor_ms']:.2f} | {q['factor_ms']:.2f} | "
              f"{m['solve_ms']:.3f} | {q['solve_ms']:.3f} | "
              f"{m['factor_ms'] / q['factor_ms']:.2f} | {m['solve_ms'] / q['solve_ms']:.1f} | "
              f"{m['residual']:.0e}, {q['residual']:.0e} |")
    print(f"(serial; CSV: {out / 'bench_lu.csv'})")


if __name__ == "__main__":
    cli.main(main)
