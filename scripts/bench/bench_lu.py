# # The LU package: MUMPS against PETSc's own LU on a plate's Newton matrix, and MUMPS's
# # scaling on the satellite's (issue 14)
#
# Table 1: the Newton matrix of one generalized-alpha step of a clamped strip (Table 1
# aluminium of the Exudyn benchmark, 1 m x 0.25 m; nx x nx/4 cells; from 32 x 8 on 1 m x
# 0.5 m with nx x nx/2 cells), the same matrix for both packages (MUMPS as the Newton solver
# runs it, without scaling). Per package: the best of three numerical factorizations (after
# the symbolic one) and the mean of 20 back solves, and the relative residual
# ||A x - b|| / ||b|| of the solve. The Newton strategy of rftc_fem/newton.py picks PETSc's
# LU where a run's cost is in its back solves (the Jacobian kept across steps, one rank, no
# multipliers); this table is why.
#
# Table 2: MUMPS with its default scaling (ICNTL(8) = 77, which picks the iterative row and
# column scaling, 7, redone at every factorization) against none (0, rftc_fem/newton.py's
# default) on the Newton matrix of the Table 1 satellite (RFTC array clamped to the free hub
# by multipliers: the saddle-point case scaling is for) after two steps of 0.05 s: the
# factorizations as above, the residuals, and how far apart the two solutions are.
#
# ```
# python scripts/bench/bench_lu.py            # 120 to 25 740 unknowns, satellite 16 x 2 to 64 x 8
# python scripts/bench/bench_lu.py --quick    # up to 1020 unknowns, satellite 8 x 1 and 16 x 2
# ```
from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from forms.plate import PlateMaterial
from rftc_fem import cli, options
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.newton import DEFAULT_OPTIONS
from rftc_fem.plate import Plate, rectangle
from rftc_fem.spacecraft import satellite
from rftc_fem.thermal import HeatModel, Sun

ALUMINIUM = PlateMaterial(E=70e9, nu=0.0, rho=2700.0, thickness=0.01, damping=0.0)
PACKAGES = ("mumps", "petsc")
SCALINGS = (77, 0)          # MUMPS's ICNTL(8): its default, none (the Newton solver's)
SATELLITE_MESHES = ((8, 1), (16, 2), (32, 4), (64, 8))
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


def satellite_matrix(nx: int, ny: int) -> MonolithicSystem:
    """The Table 1 satellite's system (free hub, RFTC array, clamp multipliers) after two
    steps of 0.05 s, its Jacobian assembled."""
    p = argparse.ArgumentParser()
    options.add_satellite_arguments(p)
    args = p.parse_args([])
    sun = Sun(args.solar_flux, np.deg2rad(args.solar_angle))
    heat = HeatModel("rftc", options.thermal_material(args), sun)
    sim = satellite(MPI.COMM_WORLD, options.plate_material(args), heat, args.length,
                    args.width, nx, ny).simulation
    sim.run(0.0, 0.1, 0.05)
    system = sim.system
    system.gather(system.x)
    system.jacobian(None, system.x, system.A, system.A)
    return system


def time_package(system: MonolithicSystem, package: str, solves: int = 20,
                 scaling: int | None = None) -> dict:
    """Best of three factorizations and the mean back solve (ms), the solve's residual and
    its solution (the same right-hand side for every call on a system). MUMPS gets the
    Newton solver's options (rftc_fem/newton.py), ``scaling`` in place of its ICNTL(8)."""
    A = system.A
    ksp = PETSc.KSP().create(A.getComm())
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("lu")
    pc.setFactorSolverType(package)
    ksp.setOperators(A)
    if package == "mumps":
        mumps = {k: v for k, v in DEFAULT_OPTIONS.items() if k.startswith("mat_mumps_")}
        if scaling is not None:
            mumps["mat_mumps_icntl_8"] = scaling
        prefix = f"bench_lu_{mumps['mat_mumps_icntl_8']}_"
        opts = PETSc.Options()
        for key, value in mumps.items():
            opts[prefix + key] = value
        ksp.setOptionsPrefix(prefix)
        ksp.setFromOptions()
    b = A.createVecLeft()
    b.setArray(np.random.default_rng(7).standard_normal(b.getLocalSize()))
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
           "residual": r.norm() / b.norm(), "x": x.getArray().copy()}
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
            t = time_package(system, package)
            del t["x"]
            rows.append({"nx": nx, "ny": ny, "unknowns": system.size, "package": package, **t})
    with open(out / "bench_lu.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    scaled = []
    for nx, ny in SATELLITE_MESHES[:2] if args.quick else SATELLITE_MESHES[1:]:
        system = satellite_matrix(nx, ny)
        t = {s: time_package(system, "mumps", scaling=s) for s in SCALINGS}
        x77, x0 = t[77].pop("x"), t[0].pop("x")
        scaled.append({"nx": nx, "ny": ny, "unknowns": system.size,
                       **{f"{k}_{s}": v for s in SCALINGS for k, v in t[s].items()},
                       "solution_difference": float(np.abs(x0 - x77).max() / np.abs(x77).max())})
    with open(out / "bench_lu_scaling.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(scaled[0]))
        w.writeheader()
        w.writerows(scaled)
    print("| unknowns | MUMPS factor (ms) | PETSc factor (ms) | MUMPS solve (ms) | "
          "PETSc solve (ms) | factor MUMPS/PETSc | solve MUMPS/PETSc | residuals |")
    print("|---|---|---|---|---|---|---|---|")
    for m, q in zip(rows[::2], rows[1::2]):
        print(f"| {m['unknowns']} | {m['factor_ms']:.2f} | {q['factor_ms']:.2f} | "
              f"{m['solve_ms']:.3f} | {q['solve_ms']:.3f} | "
              f"{m['factor_ms'] / q['factor_ms']:.2f} | {m['solve_ms'] / q['solve_ms']:.1f} | "
              f"{m['residual']:.0e}, {q['residual']:.0e} |")
    print("\nMUMPS's scaling, the satellite's Newton matrix (multipliers)")
    print("| unknowns | factor, scaled (ms) | factor, unscaled (ms) | scaled/unscaled | "
          "residuals (scaled, unscaled) | max |x_0 - x_77| / max |x_77| |")
    print("|---|---|---|---|---|---|")
    for r in scaled:
        print(f"| {r['unknowns']} | {r['factor_ms_77']:.2f} | {r['factor_ms_0']:.2f} | "
              f"{r['factor_ms_77'] / r['factor_ms_0']:.2f} | {r['residual_77']:.0e}, "
              f"{r['residual_0']:.0e} | {r['solution_difference']:.1e} |")
    print(f"(serial; CSV: {out / 'bench_lu.csv'}, {out / 'bench_lu_scaling.csv'})")


if __name__ == "__main__":
    cli.main(main)
