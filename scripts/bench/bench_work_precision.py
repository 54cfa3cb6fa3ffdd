# # Work-precision of the time integration: monolithic vs staggered vs adaptive vs RK4
# # (paper Sec. 5 and the Appendix, Eqs. 56-74; scene of Sec. 6.2)
#
# The coupled cantilever (scripts/cantilever_thermal.py, `--flux coupled`, RFTC, linear
# plate model, 8x4 elements, Q2 temperatures) is integrated over `--t-end` seconds with
#
# - the monolithic generalized-alpha / theta-method Newton of Eq. (69) at fixed steps,
# - the same with the adaptive step of [55] (`tol` in m),
# - the staggered scheme (heat with r_n, then mechanics) at fixed steps,
# - explicit fourth-order Runge-Kutta on the same semi-discrete equations
#   M qdd = -(C qd + Q_e(q, T)), M_T Tdot = -(K_T T - F_T(q, T)) (the paper's earlier approach,
#   ref. [13]): its step is bounded by the plate's stiffest (membrane) mode.
#
# Error: max over t of |P.w - P.w_ref| / max |P.w_ref| against a monolithic run with a step
# `--ref-factor` times smaller than the smallest one. Each run's wall time is measured in
# the same process (forms compiled beforehand, so JIT time is excluded).
#
# ```
# python scripts/bench/bench_work_precision.py              # table, CSV and plot in results/
# python scripts/bench/bench_work_precision.py --quick      # regression mode, < 5 min
# ```
from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from forms import heat as heat_forms
from rftc_fem import cli, compat
from rftc_fem.options import (add_flux_arguments, add_plate_arguments, apply_flux, build_plate,
                              thermal_material)
from rftc_fem.probes import PlateProbes
from rftc_fem.thermal import Sun, ThermalPlate
from rftc_fem.thermal_scene import thermal_simulation


def _scene(args):
    comm = MPI.COMM_WORLD
    plate = build_plate(comm, args)
    sun = Sun(args.q_t, np.deg2rad(args.incidence), np.deg2rad(args.sun_azimuth))
    thermal = ThermalPlate(plate, thermal_material(args), model=args.thermal_model, sun=sun,
                           space=args.temperature_space, variant=args.heat_variant,
                           theta=args.theta)
    clamp = plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))
    probe = PlateProbes(plate.mesh, {"P": (args.length, args.width)},
                        {"w": plate.r[2] - plate.R[2]})
    return plate, thermal, clamp, probe


def implicit_run(args, dt: float, coupling: str = "monolithic", tol: float | None = None):
    """(t, w, wall time, steps, Newton iterations) of one implicit run."""
    plate, thermal, clamp, probe = _scene(args)
    sim, _, _ = thermal_simulation(plate, thermal, [clamp], rho_inf=args.rho_inf,
                                   coupling=coupling)
    ts, ws = [0.0], [0.0]

    def after(t):
        v = probe.values()
        ts.append(t)
        ws.append(0.0 if v is None else float(v[0]))

    sim.after_step.append(after)
    start = time.perf_counter()
    st = sim.run(0.0, args.t_end, dt, tol=tol)
    wall = time.perf_counter() - start
    if st.status != "completed":
        raise RuntimeError(f"{coupling} dt={dt}: {st.status}")
    return np.array(ts), np.array(ws), wall, st.steps, st.newton_iterations


def rk4_run(args, dt: float):
    """Explicit RK4 on M qdd = -F(q, qd, T), M_T Tdot = -R(q, T) (same semi-discrete model)."""
    plate, thermal, clamp, probe = _scene(args)
    V, W = plate.V, thermal.V
    v = fem.Function(V)
    zero = ufl.as_vector([0.0, 0.0, 0.0])
    F_m = compat.form(plate.dynamic_residual(zero, v))
    F_h = compat.form(thermal.steady_residual())
    m = plate.material
    u, du = ufl.TrialFunction(V), ufl.TestFunction(V)
    M = compat.assemble_matrix(compat.form(m.rho * m.thickness * ufl.dot(u, du) * plate.dx),
                               [clamp])
    T, dT = ufl.TrialFunction(W), ufl.TestFunction(W)
    MT = compat.assemble_matrix(compat.form(heat_forms.capacity(
        T[0], T[1], dT[0], dT[1], m.rho, thermal.material.specific_heat, m.thickness,
        thermal.variant) * plate.dx))

    def lu(A):
        k = PETSc.KSP().create(A.getComm())
        k.setOperators(A)
        k.setType("preonly")
        k.getPC().setType("lu")
        k.getPC().setFactorSolverType("mumps")
        return k

    kM, kT = lu(M), lu(MT)
    acc, rate = fem.Function(V), fem.Function(W)

    def f(q, qd, p):
        plate.r.x.array[:] = q
        v.x.array[:] = qd
        thermal.T.x.array[:] = p
        bm = compat.assemble_vector(F_m)
        bm.scale(-1.0)
        compat.set_bc(bm.array_w, [clamp], compat.petsc_vec(plate.r).array_r, 0.0)
        kM.solve(bm, compat.petsc_vec(acc))
        bh = compat.assemble_vector(F_h)
        bh.scale(-1.0)
        kT.solve(bh, compat.petsc_vec(rate))
        acc.x.scatter_forward()
        rate.x.scatter_forward()
        return qd.copy(), acc.x.array.copy(), rate.x.array.copy()

    q, qd, p = plate.r.x.array.copy(), np.zeros_like(plate.r.x.array), thermal.T.x.array.copy()
    n = int(round(args.t_end / dt))
    ts, ws = [0.0], [0.0]
    start = time.perf_counter()
    for k in range(n):
        k1 = f(q, qd, p)
        k2 = f(q + 0.5 * dt * k1[0], qd + 0.5 * dt * k1[1], p + 0.5 * dt * k1[2])
        k3 = f(q + 0.5 * dt * k2[0], qd + 0.5 * dt * k2[1], p + 0.5 * dt * k2[2])
        k4 = f(q + dt * k3[0], qd + dt * k3[1], p + dt * k3[2])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        p = p + dt / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        if not np.all(np.isfinite(q)) or np.abs(q).max() > 1e6:  # unstable step
            return None, None, time.perf_counter() - start, k + 1, 0
        plate.r.x.array[:] = q
        vals = probe.values()
        ts.append((k + 1) * dt)
        ws.append(0.0 if vals is None else float(vals[0]))
    return np.array(ts), np.array(ws), time.perf_counter() - start, n, 0


def error(t, w, t_ref, w_ref) -> float:
    return float(np.abs(np.interp(t_ref, t, w) - w_ref).max() / np.abs(w_ref).max())


def main(args) -> list[dict]:
    comm = MPI.COMM_WORLD
    out = Path(args.out)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    dts = args.dts
    ref_dt = min(dts) / args.ref_factor
    implicit_run(args, max(dts))  # compile the forms before timing anything
    t_ref, w_ref, *_ = implicit_run(args, ref_dt)
    rows = []

    def add(method, param, res):
        t, w, wall, steps, its = res
        err = float("nan") if t is None else error(t, w, t_ref, w_ref)
        rows.append({"method": method, "param": param, "error": err, "wall_s": wall,
                     "steps": steps, "newton_iterations": its})
        if comm.rank == 0:
            print(f"{method:12s} {param:>10.3g} {err:10.3e} {wall:9.2f} {steps:7d} {its:7d}",
                  flush=True)

    if comm.rank == 0:
        print(f"reference: monolithic dt = {ref_dt:.3g} s, t_end = {args.t_end} s")
        print(f"{'method':12s} {'dt/tol':>10s} {'error':>10s} {'wall (s)':>9s} "
              f"{'steps':>7s} {'Newton':>7s}")
    for dt in dts:
        add("monolithic", dt, implicit_run(args, dt))
    for dt in dts:
        add("staggered", dt, implicit_run(args, dt, "staggered"))
    for tol in args.tols:
        add("adaptive", tol, implicit_run(args, max(dts), tol=tol))
    for dt in args.rk4_dts:
        add("rk4", dt, rk4_run(args, dt))
    if comm.rank == 0:
        with open(out / "work_precision.csv", "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
            wr.writeheader()
            wr.writerows(rows)
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(6, 4.5))
        for method in ("monolithic", "staggered", "adaptive", "rk4"):
            rr = [r for r in rows if r["method"] == method and np.isfinite(r["error"])]
            if rr:
                ax.loglog([r["wall_s"] for r in rr], [r["error"] for r in rr], "o-",
                          label=method)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("max |w - w_ref| / max |w_ref| at P")
        ax.set_title(f"Coupled cantilever (Sec. 6.2), {args.t_end:g} s")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / "work_precision.png", dpi=120)
    return rows


def from_command_line() -> list[dict]:
    """Parse the command line (rftc_fem.cli) and run the study."""
    p = cli.parser("Work-precision of monolithic / staggered / adaptive / RK4 (Sec. 6.2)",
                   "bench_work_precision", t_end=1.0, run_directory=False)
    add_plate_arguments(p, nx=8, ny=4)   # the cantilever of scripts/cantilever_thermal.py
    add_flux_arguments(p)
    p.set_defaults(model="linear")
    p.add_argument("--dts", type=cli.positive, nargs="+", default=[0.08, 0.04, 0.02, 0.01])
    p.add_argument("--tols", type=cli.positive, nargs="+", default=[1e-4, 1e-5, 1e-6])
    # RK4 is unstable above ~1.5e-5 s here (the BFS plate's membrane modes)
    p.add_argument("--rk4-dts", type=cli.positive, nargs="+", default=[1e-5])
    p.add_argument("--ref-factor", type=cli.positive, default=4.0)
    args = cli.parse(p, quick=dict(t_end=0.2, dts=[0.02, 0.01], tols=[1e-5], rk4_dts=[1e-5]))
    apply_flux(args)
    return main(args)


if __name__ == "__main__":
    cli.main(from_command_line)
