# # Verification of the ANCF thin-plate element (paper Sec. 2, Eqs. 1-17)
#
# Named cases with closed-form answers, each with every physical and numerical parameter
# settable on the command line:
#
# ```
# python scripts/checks/verification.py clamped-plate --nx 16 --ny 16
# mpirun -n 2 python scripts/checks/verification.py cantilever-vibration --rho-inf 1.0
# python scripts/checks/verification.py cantilever-moment --turns 1 -rftc_snes_monitor
# ```
#
# Each writes `DIR/summary.json` (default DIR: results/verification/CASE) with a `result`
# object and, for the dynamic case, `DIR/probes.csv` and a plot. References (Timoshenko &
# Woinowsky-Krieger, *Theory of Plates and Shells*, Tables 8 and 35; Euler-Bernoulli
# cantilever eigenvalue 1.8751) sit beside the results as `reference`. With `--check` the
# script compares the result with its reference (`CHECKS`: the measure and its tolerance,
# `--check-tol` to change it), prints both numbers and exits with status 1 outside it.
from __future__ import annotations

import argparse
import inspect
import time
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from forms.plate import PlateMaterial
from rftc_fem import cli, compat, io
from rftc_fem.analysis import BETA_L, crossing_frequency
from rftc_fem.assembly import MonolithicSystem
from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
from rftc_fem.newton import NewtonSolver
from rftc_fem.plate import MEMBRANE_RULES, Plate, rectangle
from rftc_fem.probes import PlateProbes
from rftc_fem.simulation import Simulation, solve_static

# Closed forms: centre deflection w = c q a^4 / D of a uniformly loaded square plate
# (Timoshenko & Woinowsky-Krieger, Table 35 clamped, Table 8 simply supported, nu = 0.3
# independent), first cantilever eigenvalue beta1 L = 1.8751.
CLAMPED_SQUARE = 0.00126532
SIMPLY_SUPPORTED_SQUARE = 0.00406235


def _material(p: dict) -> PlateMaterial:
    return PlateMaterial(E=p["E"], nu=p["nu"], rho=p.get("rho", 1.0), thickness=p["h"])


# ## Uniformly loaded rectangular plates
# Linear or nonlinear Kirchhoff plate under pressure q along +z; clamped: all of r, r_x, r_y,
# r_xy held on the edges; simply supported: r and the slope along each edge held. With q
# small (w/h ~ 1e-3) the nonlinear model matches the linear plate to ~1e-6.
def plate_under_pressure(a: float = 1.0, b: float = 1.0, h: float = 0.01, E: float = 1e9,
                         nu: float = 0.3, q: float = 1.0, nx: int = 16, ny: int = 16,
                         linear: bool = False, support: str = "clamped",
                         quadrature_degree: int = 6, membrane: str = "full") -> dict:
    """Centre deflection of a clamped or simply supported plate under uniform pressure."""
    mat = PlateMaterial(E=E, nu=nu, rho=1.0, thickness=h)
    plate = Plate(rectangle(MPI.COMM_WORLD, a, b, nx, ny), mat, linear=linear,
                  quadrature_degree=quadrature_degree, membrane=membrane)
    on_x = lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], a)  # noqa: E731
    on_y = lambda x: np.isclose(x[1], 0.0) | np.isclose(x[1], b)  # noqa: E731
    if support == "clamped":
        bcs = [plate.fix(plate.vertices_where(lambda x: on_x(x) | on_y(x)))]
    elif support == "simply-supported":
        bcs = [plate.fix(plate.vertices_where(on_x), ("r", "r_y")),
               plate.fix(plate.vertices_where(on_y), ("r", "r_x"))]
    else:
        raise ValueError(f"support must be 'clamped' or 'simply-supported', got {support!r}")
    dr = ufl.TestFunction(plate.V)
    load = fem.Constant(plate.mesh, 0.0)
    F = plate.elastic_residual() - load * dr[2] * plate.dx
    system = MonolithicSystem([plate.r], [F], bcs)
    newton = NewtonSolver(system)
    stats = solve_static(newton, lambda s: setattr(load, "value", s * q))
    probe = PlateProbes(plate.mesh, {"C": (0.5 * a, 0.5 * b)}, {"w": plate.r[2] - plate.R[2]})
    w = probe.values()
    w = MPI.COMM_WORLD.bcast(None if w is None else float(w[0]), root=0)
    ref = (CLAMPED_SQUARE if support == "clamped" else SIMPLY_SUPPORTED_SQUARE) * q * a**4 / \
        mat.bending_stiffness if np.isclose(a, b) else None
    return {"result": {"w_center": w}, "reference": {"w_center": ref},
            "dofs": system.size, "newton_iterations": stats.newton_iterations,
            "status": stats.status}


# ## Cantilever strip rolled up by an end moment
# A conservative end moment m per unit width does the work m*theta, theta the rotation of
# the edge tangent r_x in the x-z plane. Within a load step the increment
# dtheta = atan2(-(t_prev x r_x).e_y, t_prev . r_x) from the previous tangent t_prev stays
# small, so theta never wraps. For nu = 0, m = turns * 2 pi D / L bends the strip into an
# arc of radius L / (2 pi turns): one turn brings the tip back to the root.
def cantilever_moment(L: float = 1.0, b: float = 0.1, h: float = 0.01, E: float = 1e9,
                      nu: float = 0.0, turns: float = 1.0, nx: int = 16, ny: int = 1,
                      steps: int = 20, quadrature_degree: int = 6,
                      membrane: str = "full") -> dict:
    """Tip (free-edge midpoint) of a cantilever strip under an end moment."""
    mat = PlateMaterial(E=E, nu=nu, rho=1.0, thickness=h)
    plate = Plate(rectangle(MPI.COMM_WORLD, L, b, nx, ny), mat,
                  quadrature_degree=quadrature_degree, membrane=membrane)
    bcs = [plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))]
    ds_tip = plate.edge_measure(lambda x: np.isclose(x[0], L))
    r_prev = fem.Function(plate.V)
    r_prev.x.array[:] = plate.r.x.array
    t_prev, t = ufl.grad(r_prev)[:, 0], ufl.grad(plate.r)[:, 0]
    atan2 = getattr(ufl, "atan2", None) or ufl.atan_2
    dtheta = atan2(-ufl.cross(t_prev, t)[1], ufl.dot(t_prev, t))
    m = fem.Constant(plate.mesh, 0.0)
    m_total = turns * 2.0 * np.pi * mat.bending_stiffness / L
    F = plate.elastic_residual() - m * ufl.derivative(dtheta * ds_tip, plate.r,
                                                      ufl.TestFunction(plate.V))
    system = MonolithicSystem([plate.r], [F], bcs)
    newton = NewtonSolver(system)

    def set_load(s: float) -> None:
        m.value = s * m_total

    stats = solve_static(newton, set_load, steps,
                         after_step=lambda s: r_prev.x.array.__setitem__(slice(None),
                                                                         plate.r.x.array))
    probe = PlateProbes(plate.mesh, {"tip": (L, 0.5 * b)},
                        {"x": plate.r[0], "y": plate.r[1], "z": plate.r[2]})
    tip = MPI.COMM_WORLD.bcast(probe.values(), root=0)
    radius = L / (2.0 * np.pi * turns)
    phi = 2.0 * np.pi * turns
    ref = [radius * np.sin(phi), 0.5 * b, radius * (1.0 - np.cos(phi))]
    return {"result": {"tip": [float(v) for v in tip]}, "reference": {"tip": ref},
            "dofs": system.size, "newton_iterations": stats.newton_iterations,
            "load_steps": stats.steps, "rejected_steps": stats.rejected_steps,
            "status": stats.status}


# ## Free vibration of a cantilever strip
# Released from the static deflection under a small tip line load; generalized-alpha
# (Eqs. 56-65) with spectral radius rho_inf. The first frequency comes from the up-crossings
# of the tip deflection; the total energy K + U is tracked each step.
def cantilever_vibration(L: float = 1.0, b: float = 0.1, h: float = 0.01, E: float = 1e9,
                         nu: float = 0.0, rho: float = 100.0, nx: int = 16, ny: int = 1,
                         dt: float | None = None, t_end: float | None = None,
                         periods: float = 10.0, rho_inf: float = 1.0, tip_ratio: float = 1e-3,
                         out: Path | None = None, progress: bool = False,
                         quadrature_degree: int = 6, tol: float | None = None,
                         membrane: str = "full") -> dict:
    """First frequency and energy drift of a cantilever strip in free vibration.

    ``tol``: local error tolerance (m) of the adaptive step (dt is then the largest step)."""
    comm = MPI.COMM_WORLD
    mat = PlateMaterial(E=E, nu=nu, rho=rho, thickness=h)
    f_ref = BETA_L[0]**2 / (2.0 * np.pi * L**2) * np.sqrt(mat.bending_stiffness / (rho * h))
    dt = 1.0 / (50.0 * f_ref) if dt is None else dt
    t_end = periods / f_ref if t_end is None else t_end
    plate = Plate(rectangle(comm, L, b, nx, ny), mat, quadrature_degree=quadrature_degree,
                  membrane=membrane)
    bcs = [plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))]
    dr = ufl.TestFunction(plate.V)
    ds_tip = plate.edge_measure(lambda x: np.isclose(x[0], L))
    # static pre-deflection: tip line load P/b with w_tip = P L^3 / (3 EI) = tip_ratio * L
    P = tip_ratio * L * 3.0 * mat.bending_stiffness * b / L**3
    load = fem.Constant(plate.mesh, P / b)
    static = MonolithicSystem([plate.r], [plate.elastic_residual() - load * dr[2] * ds_tip], bcs)
    solve_static(NewtonSolver(static, prefix="rftc_static_"), lambda s: None)

    alpha = GeneralizedAlpha(plate.r, AlphaParameters(rho_inf))
    F = plate.dynamic_residual(alpha.acceleration, alpha.velocity)
    system = MonolithicSystem([plate.r], [F], bcs)
    # consistent initial acceleration: M qdd_0 = -Q_e(q_0)  (load released at t = 0)
    alpha.set_initial(acceleration=plate.initial_acceleration(bcs))
    energy = compat.form(plate.kinetic_energy(alpha.v_function) + plate.strain_energy())
    probes = PlateProbes(plate.mesh, {"P": (L, 0.5 * b)}, {"w": plate.r[2] - plate.R[2]})
    out = Path(out) if out is not None else None
    csv = io.ProbeCSV(out / "probes.csv", [*probes.names, "energy"]) if out else None
    hist_t, hist_w, hist_e = [], [], []

    def record(t: float) -> None:
        vals = probes.values()
        e = compat.assemble_scalar(energy)
        if comm.rank == 0:
            hist_t.append(t)
            hist_w.append(vals[0])
            hist_e.append(e)
            if csv:
                csv.write(t, [*vals, e])

    record(0.0)
    bar = _progress(t_end) if progress and comm.rank == 0 else None
    sim = Simulation(system, [alpha], after_step=record)
    stats = sim.run(0.0, t_end, dt, progress=(lambda t: bar.update(t - bar.n)) if bar else None,
                    tol=tol)
    if bar:
        bar.close()
    result = {}
    if comm.rank == 0:
        t_arr, w_arr, e_arr = map(np.array, (hist_t, hist_w, hist_e))
        result = {"f1_hz": crossing_frequency(t_arr, w_arr),
                  "energy_drift": float((e_arr[-1] - e_arr[0]) / e_arr[0]),
                  "energy_max_increase": float(np.max(np.diff(e_arr)) / e_arr[0])}
        if csv:
            csv.close()
            io.plot_probes({"t": t_arr, "P.w": w_arr, "energy": e_arr},
                           out / "tip_deflection.png", ["P.w", "energy"],
                           title=f"Cantilever strip, rho_inf = {rho_inf}",
                           ylabels=["tip w (m)", "K + U (J)"],
                           stopped_at=None if stats.status == "completed" else stats.t)
    result = comm.bcast(result, root=0)
    return {"result": result, "reference": {"f1_hz": f_ref}, "dofs": system.size,
            "steps": stats.steps, "rejected_steps": stats.rejected_steps,
            "newton_iterations": stats.newton_iterations, "status": stats.status,
            "dt": dt, "t_end": t_end, "rho_inf": rho_inf, "tol": tol,
            "dt_min_used": stats.dt_min, "error_rejections": stats.error_rejections}


def _progress(total: float):
    from tqdm import tqdm
    return tqdm(total=total, unit="s", bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s")


# ## Objectivity: a rigid motion produces no elastic force
# r = c + Q X for a finite rotation Q (Rodrigues, axis `axis`, angle `angle`) and translation
# c is bicubic, so the Hermite interpolant is exact and Q_e(q) must vanish to round-off.
def rigid_motion(a: float = 1.0, b: float = 0.5, h: float = 0.01, E: float = 1e9,
                 nu: float = 0.3, nx: int = 6, ny: int = 3, angle: float = 1.1,
                 axis: tuple = (1.0, 2.0, 3.0), translation: tuple = (0.3, -0.2, 0.5),
                 quadrature_degree: int = 6) -> dict:
    """Max |Q_e| of a free plate after a finite rigid motion."""
    k = np.asarray(axis, dtype=float)
    k /= np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    Q = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    c = np.asarray(translation, dtype=float)

    def moved(X):
        return ufl.as_vector([float(c[i]) + float(Q[i, 0]) * X[0] + float(Q[i, 1]) * X[1]
                              for i in range(3)])

    mat = PlateMaterial(E=E, nu=nu, rho=1.0, thickness=h)
    plate = Plate(rectangle(MPI.COMM_WORLD, a, b, nx, ny), mat, initial=moved,
                  quadrature_degree=quadrature_degree)
    Fe = compat.assemble_vector(compat.form(plate.elastic_residual()))
    fmax = Fe.norm(PETSc.NormType.NORM_INFINITY)
    return {"result": {"max_elastic_force": fmax},
            "reference": {"max_elastic_force": 0.0,
                          "force_scale": E * h * (a / nx) * (b / ny)},
            "dofs": plate.num_dofs, "status": "completed"}


CASES = {
    "clamped-plate": lambda **p: plate_under_pressure(support="clamped", **p),
    "simply-supported-plate": lambda **p: plate_under_pressure(support="simply-supported", **p),
    "cantilever-moment": cantilever_moment,
    "cantilever-vibration": cantilever_vibration,
    "rigid-motion": rigid_motion,
}


# ## --check: how far each result is from its reference, and how far it may be
# (the tolerances of tests/test_plate_statics.py and tests/test_plate_dynamics.py)
def _relative(key: str):
    return lambda s: abs(s["result"][key] / s["reference"][key] - 1.0)


CHECKS = {
    # 16 x 16 BFS: discretisation error 1e-5, the nonlinear model at w/h ~ 1e-3 adds ~1e-6
    "clamped-plate": ("|w_center / closed form - 1|", _relative("w_center"), 1e-3),
    "simply-supported-plate": ("|w_center / closed form - 1|", _relative("w_center"), 1e-3),
    # 1 % of L; the discretisation error at nx = 16 is 6e-4 L
    "cantilever-moment": ("|tip - arc| / L", lambda s: float(np.linalg.norm(
        np.subtract(s["result"]["tip"], s["reference"]["tip"])) / s["parameters"].get("L", 1.0)),
        1e-2),
    # 2 %; at dt = T1/50 the trapezoidal rule's period error is 0.13 %
    "cantilever-vibration": ("|f1 / Euler-Bernoulli - 1|", _relative("f1_hz"), 2e-2),
    # round-off: ~10 eps per strain, force scale E h a_e b_e
    "rigid-motion": ("max |Q_e| / (E h a_e b_e)", lambda s: s["result"]["max_elastic_force"] /
                     s["reference"]["force_scale"], 1e3 * np.finfo(float).eps),
}


def check(case: str, summary: dict, tolerance: float | None = None) -> dict:
    """The --check record of a case: measure, its value, the tolerance, passed or not."""
    measure, error, default = CHECKS[case]
    tol = default if tolerance is None else tolerance
    value = float(error(summary))
    return {"measure": measure, "value": value, "tolerance": tol,
            "passed": bool(np.isfinite(value) and value <= tol)}


def main(case: str, out: Path | None = None, **params) -> dict:
    """Run one named case; write DIR/summary.json (rank 0) and return the summary."""
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}; choose from {sorted(CASES)}")
    start = time.perf_counter()
    parameters = dict(params)
    if out is not None:
        io.write_summary(Path(out) / "summary.json",
                         {"scene": f"verification/{case}", "status": "running",
                          "mpi_ranks": MPI.COMM_WORLD.size, "parameters": parameters})
    if case == "cantilever-vibration":
        params["out"] = out
    summary = CASES[case](**params)
    summary.update({"scene": f"verification/{case}", "mpi_ranks": MPI.COMM_WORLD.size,
                    "wall_time_s": time.perf_counter() - start, "parameters": parameters})
    summary.setdefault("steps", summary.get("load_steps", 1))
    summary.setdefault("rejected_steps", 0)
    if out is not None:
        io.write_summary(Path(out) / "summary.json", summary)
    return summary


def case_parameters(case: str) -> set[str]:
    """Keyword parameters the case's function takes (those a user may set)."""
    fn = plate_under_pressure if case.endswith("plate") else CASES[case]
    return set(inspect.signature(fn).parameters) - {"support", "out", "progress"}


def from_command_line() -> dict:
    """Parse the command line (rftc_fem.cli), run the case and, with --check, judge it."""
    p = cli.parser("ANCF plate verification cases (paper Sec. 2)", "verification")
    p.add_argument("case", choices=sorted(CASES))
    for name, kind, what in [("a", cli.positive, "plate length (m)"),
                             ("b", cli.positive, "plate width (m)"),
                             ("L", cli.positive, "strip length (m)"),
                             ("h", cli.positive, "thickness (m)"),
                             ("E", cli.positive, "Young's modulus (Pa)"),
                             ("nu", cli.poisson_ratio, "Poisson ratio"),
                             ("q", cli.finite, "pressure (Pa)"),
                             ("rho", cli.positive, "density (kg/m^3)"),
                             ("turns", cli.finite, "end moment in turns of the strip"),
                             ("angle", cli.finite, "rigid rotation angle (rad)"),
                             ("periods", cli.positive, "run length in first periods "
                                                       "(cantilever-vibration)")]:
        p.add_argument(f"--{name}", type=kind, help=what)
    p.add_argument("--nx", type=cli.count)
    p.add_argument("--ny", type=cli.count)
    p.add_argument("--steps", type=cli.count, help="load steps (cantilever-moment)")
    p.add_argument("--dt", type=cli.positive, help="time step (s)")
    p.add_argument("--t-end", type=cli.positive, help="end time (s)")
    p.add_argument("--rho-inf", type=cli.unit_interval)
    p.add_argument("--tol", type=cli.positive, help="adaptive step: local error tolerance (m)")
    p.add_argument("--linear", action="store_true", help="small-deformation plate model")
    p.add_argument("--quadrature-degree", type=cli.count)
    p.add_argument("--membrane", choices=MEMBRANE_RULES,
                   help="integration of the normal membrane strains: full (default) or "
                        "reduced (2x2 points: no membrane locking; clamped cases)")
    p.add_argument("--check", action="store_true",
                   help="compare with the closed form; exit status 1 outside the tolerance")
    p.add_argument("--check-tol", type=cli.positive,
                   help="tolerance of --check (default: the case's, see CHECKS)")
    flags = {"case", "out", "overwrite", "quick", "no_progress", "log_level", "traceback",
             "linear", "check", "check_tol"}

    def cross_check(args: argparse.Namespace) -> None:
        if args.out == p.get_default("out"):
            args.out = args.out / args.case
        given = {k for k, v in vars(args).items()
                 if v is not None and not k.startswith("_") and k not in flags}
        allowed = case_parameters(args.case) | ({"linear"} if args.linear else set())
        extra = sorted(given - allowed)
        if extra:
            raise cli.UsageError(f"argument --{extra[0].replace('_', '-')}: not a parameter "
                                 f"of {args.case}")
        if args.linear and "linear" not in case_parameters(args.case):
            raise cli.UsageError(f"argument --linear: not a parameter of {args.case}")
        if args.turns == 0:  # the arc's radius L / (2 pi turns)
            raise cli.UsageError("argument --turns: must not be 0")
        if args.check and args.case.endswith("plate") and (args.a or 1.0) != (args.b or 1.0):
            raise cli.UsageError("argument --check: the closed form is for a square plate "
                                 "(--a = --b)")

    args = cli.parse(p, check=cross_check)
    params = {k: v for k, v in vars(args).items()
              if v is not None and not k.startswith("_") and k not in flags}
    if args.linear:
        params["linear"] = True
    if args.case == "cantilever-vibration":
        params["progress"] = not args.no_progress
        if args.quick:
            params.setdefault("periods", 2.0)
    s = main(args.case, out=args.out, **params)
    if MPI.COMM_WORLD.rank == 0:
        print(f"{args.case}: {s['result']}  (reference {s['reference']}, status {s['status']})")
    if args.check and s["status"] == "completed":
        s["check"] = check(args.case, s, args.check_tol)
        io.write_summary(Path(args.out) / "summary.json", s)
        c = s["check"]
        line = f"{args.case}: {c['measure']} = {c['value']:.3e}, tolerance {c['tolerance']:.3e}"
        if not c["passed"]:
            raise cli.CheckFailed(line)
        if MPI.COMM_WORLD.rank == 0:
            print(f"check passed: {line}")
    return s


if __name__ == "__main__":
    cli.main(from_command_line)
