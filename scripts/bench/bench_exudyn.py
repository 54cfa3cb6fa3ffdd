# # Peer benchmark: our ANCF plate (DOLFINx) against Exudyn's ObjectANCFThinPlate (issue 6)
#
# One cantilever plate, L x b x h, clamped at x = 0 (every nodal coordinate of the root edge
# held: r, r_x, r_y, r_xy in ours, r, r_x, r_y in Exudyn, whose NodePointSlope12 has no r_xy),
# loaded by a dead line load of total P along +z on the free edge x = L (ours: P/b ds on the
# edge; Exudyn: `shells.ApplyEdgeLoad(..., distributed=True)`, the work-equivalent load at two
# Gauss points per edge element). Both codes solve the same Kirchhoff plate with
# Green-Lagrange membrane strain and curvature r_xx.n (paper Eq. 6); with nu = 0 the exact
# solution does not depend on y, so the plate is a strip in cylindrical bending and has
# closed-form references:
#
# - (a) static large deflection, P = alpha EI / L^2 (alpha = 1.5: tip deflection 0.41 L) in
#   `--load-steps` equal load steps. Reference: the elastica of the same strip, solved here
#   with scipy (shooting), with the plate's extensibility, theta' = m / (EI lam^2),
#   m' = -P lam cos(theta), EA (lam^3 - lam)/2 + m^2 / (EI lam^3) = P sin(theta) (lam the
#   stretch of the axis, m(L) = 0); the inextensible elastica is printed beside it.
# - (b1) free vibration in the linear limit: released from the static deflection under
#   alpha = 0.01 (tip 0.0033 L), `--periods-linear` periods; f1 from the up-crossings of the
#   tip deflection against Euler-Bernoulli, f1 = 1.8751^2 / (2 pi L^2) sqrt(EI / (rho A)).
# - (b2) nonlinear free vibration: released from the deflection of (a), one period of the
#   linear f1; error max_t |w - w_ref| / max |w_ref| against our converged run (a mesh twice
#   as fine as the finest benchmarked one, ny = 1, a step 4 times smaller than the smallest).
#
# Both integrate with generalized-alpha (`--rho-inf`, Exudyn's default 0.9) at fixed steps
# of T1 / spp (T1 = 1/f1). Exudyn is given its best working settings (measured): Lobatto/Gauss
# reduced integration (`useReducedOrderIntegration=1`; its full 5x5 Gauss integration is a
# separate static series), its sparse LU (EigenSparse), one thread, modified Newton (its
# default) in (b1) and full Newton in (b2), where its modified Newton diverges. Ours: PETSc
# SNES Newton with MUMPS LU, 4x4 Gauss points, in the time integration the modified Newton
# of the Sec. 6 plates (the Jacobian kept across steps while it converges,
# rftc_fem/newton.py; `-rftc_jacobian_reuse no` on the command line: full Newton). In (a)
# and (b2) ours also runs as `ours-reduced`: the normal membrane strains at 2x2 points
# (`Plate(membrane="reduced")`, selective integration against membrane locking).
#
# Timing (serial, `time.perf_counter`): `solve_s` is the static solve, or the time
# integration including the initial accelerations. Model building is `setup_s` (ours: mesh,
# spaces, forms, with the kernels already in the FFCx cache; Exudyn: Python model + Assemble).
# Our one-off JIT compilation of the forms is excluded from both (a run of ours during which
# FFCx compiled anything is run again) and measured separately in a fresh process with an
# empty FFCx cache (`jit_cold_s` on every row of ours). Before timing, each code solves the
# smallest case once (warm-up).
#
# ```
# python scripts/bench/bench_exudyn.py --quick     # regression mode, < 5 min
# python scripts/bench/bench_exudyn.py             # the table of docs/benchmarks.md
# ```
#
# Writes `DIR/bench_exudyn.csv` and `DIR/bench_exudyn.png` (error against wall time, log-log).
# Needs the optional package exudyn (`pip install -e .[bench]`).
from __future__ import annotations

import argparse
import csv
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import ufl  # noqa: E402
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

from forms.plate import PlateMaterial  # noqa: E402
from rftc_fem import cli, compat  # noqa: E402
from rftc_fem.analysis import BETA_L, crossing_frequency  # noqa: E402
from rftc_fem.assembly import MonolithicSystem  # noqa: E402
from rftc_fem.integrators import PREDICTORS, AlphaParameters, GeneralizedAlpha, \
    check_predictor  # noqa: E402
from rftc_fem.newton import NewtonSolver  # noqa: E402
from rftc_fem.plate import Plate, rectangle  # noqa: E402
from rftc_fem.probes import PlateProbes  # noqa: E402
from rftc_fem.script_runs import child_env  # noqa: E402
from rftc_fem.simulation import Simulation, solve_static  # noqa: E402

GEOMETRY = dict(L=1.0, b=0.25, h=0.01, E=70e9, nu=0.0, rho=2700.0)
ALPHA_STATIC = 1.5  # P L^2 / EI of (a) and of the release in (b2)
ALPHA_LINEAR = 0.01  # release of (b1)
OURS = {"full": "ours", "reduced": "ours-reduced"}  # our code's name per membrane rule
COLUMNS = ["case", "code", "nx", "ny", "spp", "dofs", "error", "value", "reference",
           "solve_s", "setup_s", "jit_cold_s", "newton_its", "steps", "status"]
INSTALL_HINT = ("bench_exudyn.py needs the Python package 'exudyn' (Exudyn's "
                "ObjectANCFThinPlate); install it with `.venv/bin/pip install exudyn` or "
                "`.venv/bin/pip install -e .[bench]`")


def _exudyn():
    """The exudyn module, or exit naming the missing package and how to install it."""
    try:
        import exudyn
        import exudyn.shells  # noqa: F401
    except ImportError as err:
        raise SystemExit(f"{INSTALL_HINT} ({err})") from None
    return exudyn


def _stiffness() -> tuple[float, float]:
    """(EI, EA) of the strip (nu = 0: the plate's D b and E h b)."""
    g = GEOMETRY
    return g["E"] * g["b"] * g["h"]**3 / 12.0, g["E"] * g["b"] * g["h"]


def f1_euler_bernoulli() -> float:
    """First bending frequency (Hz) of the clamped-free Euler-Bernoulli beam."""
    g = GEOMETRY
    EI, _ = _stiffness()
    return BETA_L[0]**2 / (2.0 * np.pi * g["L"]**2) * np.sqrt(EI / (g["rho"] * g["b"] * g["h"]))


# ## The elastica (independent of both codes)
# State (theta, m, x, z) along the material coordinate s; shooting on m(0) until m(L) = 0.
def elastica_tip(alpha: float, extensible: bool = True) -> np.ndarray:
    """Tip (x, z) of the clamped strip under the dead tip load P = alpha EI / L^2 along z."""
    L = GEOMETRY["L"]
    EI, EA = _stiffness()
    P = alpha * EI / L**2

    def stretch(theta: float, m: float) -> float:
        if not extensible:
            return 1.0
        lam = 1.0
        for _ in range(30):  # Newton on EA (lam^3 - lam)/2 + m^2/(EI lam^3) - P sin(theta)
            g = 0.5 * EA * (lam**3 - lam) + m**2 / (EI * lam**3) - P * np.sin(theta)
            dg = 0.5 * EA * (3 * lam**2 - 1) - 3 * m**2 / (EI * lam**4)
            step = g / dg
            lam -= step
            if abs(step) < 1e-15:
                break
        return lam

    def rhs(_, y):
        theta, m = y[0], y[1]
        lam = stretch(theta, m)
        return [m / (EI * lam**2), -P * lam * np.cos(theta), lam * np.cos(theta),
                lam * np.sin(theta)]

    def shoot(m0: float):
        return solve_ivp(rhs, (0.0, L), [0.0, m0, 0.0, 0.0], rtol=1e-12, atol=1e-14)

    m0 = brentq(lambda m0: shoot(m0).y[1, -1], 0.2 * P * L, 1.01 * P * L, xtol=1e-15)
    return shoot(m0).y[2:, -1]


# ## Our plate
def _material() -> PlateMaterial:
    g = GEOMETRY
    return PlateMaterial(E=g["E"], nu=g["nu"], rho=g["rho"], thickness=g["h"])


class OurCantilever:
    """The tip-loaded cantilever plate on an nx x ny mesh (forms built, not yet solved)."""

    def __init__(self, nx: int, ny: int, membrane: str = "full") -> None:
        g = GEOMETRY
        L, b = g["L"], g["b"]
        self.plate = plate = Plate(rectangle(MPI.COMM_WORLD, L, b, nx, ny), _material(),
                                   membrane=membrane)
        self.bcs = [plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))]
        dr = ufl.TestFunction(plate.V)
        ds_tip = plate.edge_measure(lambda x: np.isclose(x[0], L))
        self.line_load = fem.Constant(plate.mesh, 0.0)
        self.static = MonolithicSystem(
            [plate.r], [plate.elastic_residual() - self.line_load * dr[2] * ds_tip], self.bcs)
        # with nu = 0 the whole tip edge moves alike: the corner (L, 0) is the probe (a vertex
        # at the same reference coordinates on every mesh, so one compiled expression)
        self.probe = PlateProbes(plate.mesh, {"tip": (L, 0.0)},
                                 {"x": plate.r[0], "w": plate.r[2] - plate.R[2]})
        self.newton_static = NewtonSolver(self.static, prefix="rftc_static_")
        self.alpha = self.dynamic = None

    def prepare_dynamics(self, rho_inf: float) -> None:
        """Build the unloaded dynamic system (generalized-alpha) on the current state."""
        self.alpha = GeneralizedAlpha(self.plate.r, AlphaParameters(rho_inf))
        F = self.plate.dynamic_residual(self.alpha.acceleration, self.alpha.velocity)
        self.dynamic = MonolithicSystem([self.plate.r], [F], self.bcs)

    def solve_static(self, alpha: float, steps: int):
        """Load-stepped static solve under P = alpha EI / L^2; returns the RunStats."""
        EI, _ = _stiffness()
        P = alpha * EI / GEOMETRY["L"]**2
        b = GEOMETRY["b"]
        return solve_static(self.newton_static,
                            lambda s: setattr(self.line_load, "value", s * P / b), steps)

    def tip(self) -> np.ndarray:
        """(x, w) of the tip corner."""
        return np.asarray(self.probe.values(), dtype=float)


def _jit_count() -> int:
    """Number of compiled kernels (.so) in DOLFINx's JIT cache directory."""
    return sum(1 for _ in compat.jit_cache_dir().glob("**/*.so"))


def without_jit(run):
    """Decorator: a run of ours during which FFCx compiled a kernel is run again (the kernels
    are then cached), so that neither setup_s nor solve_s contains JIT time."""
    def wrapped(*args, **kwargs):
        before = _jit_count()
        row = run(*args, **kwargs)
        if _jit_count() != before:
            row = run(*args, **kwargs)
        return row
    wrapped.__doc__ = run.__doc__
    return wrapped


@without_jit
def ours_static(nx: int, ny: int, alpha: float, steps: int, membrane: str = "full") -> dict:
    """Row of case (a) for our plate (``membrane``: the rule of the normal membrane strains,
    code "ours" or "ours-reduced")."""
    t0 = time.perf_counter()
    c = OurCantilever(nx, ny, membrane)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    st = c.solve_static(alpha, steps)
    solve = time.perf_counter() - t0
    return dict(code=OURS[membrane], nx=nx, ny=ny, dofs=c.static.size, tip=c.tip(),
                solve_s=solve,
                setup_s=setup, newton_its=st.newton_iterations, steps=st.steps,
                status=st.status)


@without_jit
def ours_dynamic(nx: int, ny: int, alpha: float, spp: int, periods: float, rho_inf: float,
                 steps: int, predictor: str = "velocity", membrane: str = "full") -> dict:
    """Tip history after release from the static deflection under alpha (our plate);
    ``predictor``: Newton's start in each step (rftc_fem/integrators.py)."""
    T1 = 1.0 / f1_euler_bernoulli()
    t0 = time.perf_counter()
    c = OurCantilever(nx, ny, membrane)
    c.solve_static(alpha, steps)  # pre-deflection (not timed; same in both codes)
    c.prepare_dynamics(rho_inf)
    setup = time.perf_counter() - t0
    ts, ws = [0.0], [c.tip()[1]]

    def record(t: float) -> None:
        ts.append(t)
        ws.append(c.tip()[1])

    t0 = time.perf_counter()
    c.alpha.set_initial(acceleration=c.plate.initial_acceleration(c.bcs))
    c.alpha.predictor = check_predictor(predictor)    # -rftc_predictor still wins
    sim = Simulation(c.dynamic, [c.alpha], after_step=record,
                     newton_options={"jacobian_reuse": "yes"})
    st = sim.run(0.0, periods * T1, T1 / spp)
    solve = time.perf_counter() - t0
    return dict(code=OURS[membrane], nx=nx, ny=ny, spp=spp, dofs=c.dynamic.size,
                t=np.array(ts),
                w=np.array(ws), solve_s=solve, setup_s=setup, newton_its=st.newton_iterations,
                steps=st.steps, status=st.status)


# ## Exudyn's ObjectANCFThinPlate
# `shells.ShellMesh` makes NodePointSlope12 nodes (r, r_x, r_y) and the elements with the
# plane-stress matrices of E, nu, h; `AddClampToGround` holds all 9 coordinates of a node by
# CoordinateConstraints (Lagrange multipliers).
class ExudynCantilever:
    """The same cantilever in Exudyn (model built and assembled)."""

    def __init__(self, nx: int, ny: int, alpha: float, reduced: bool = True) -> None:
        exu = _exudyn()
        from exudyn.itemInterface import SensorNode
        from exudyn.shells import AddClampToGround, ApplyEdgeLoad, ShellMesh
        g = GEOMETRY
        L, b = g["L"], g["b"]
        EI, _ = _stiffness()
        self.exu = exu
        self.SC = exu.SystemContainer()
        self.mbs = mbs = self.SC.AddSystem()
        mesh = ShellMesh(vertices=[[0, 0, 0], [L, 0, 0], [L, b, 0], [0, b, 0]],
                         numberOfElementsX=nx, numberOfElementsY=ny, youngsModulus=g["E"],
                         poissonsRatio=g["nu"], density=g["rho"], thickness=g["h"])
        mesh.CreateANCFThinPlateElements(mbs, useReducedOrderIntegration=int(reduced))
        for n in mesh.boundaryNodeNumbers["left"]:
            AddClampToGround(mbs, n)
        first = mbs.systemData.NumberOfLoads()
        ApplyEdgeLoad(mbs, mesh, "right", loadVector=[0.0, 0.0, alpha * EI / L**2],
                      distributed=True)
        self.loads = list(range(first, mbs.systemData.NumberOfLoads()))
        self.tip_node = mesh.boundaryNodeNumbers["right"][0]
        self.sensor = mbs.AddSensor(SensorNode(
            nodeNumber=self.tip_node, storeInternal=True, writeToFile=False,
            outputVariableType=exu.OutputVariableType.Displacement))
        mbs.Assemble()
        self.dofs = len(mbs.systemData.GetODE2Coordinates()) + \
            len(mbs.systemData.GetAECoordinates())

    def settings(self):
        exu = self.exu
        s = exu.SimulationSettings()
        s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        s.parallel.numberOfThreads = 1
        s.solution.file.write = False
        s.staticSolver.verboseMode = 0
        s.timeIntegration.verboseMode = 0
        return s

    def solve_static(self, steps: int) -> tuple[bool, int]:
        """Static solve in ``steps`` load steps; (converged, Newton iterations)."""
        s = self.settings()
        s.staticSolver.numberOfLoadSteps = steps
        try:
            ok = self.mbs.SolveStatic(s, updateInitialValues=True)
        except self.exu.SolverError:
            ok = False
        return bool(ok), int(self.mbs.sys["staticSolver"].it.newtonStepsCount)

    def tip(self) -> np.ndarray:
        """(x, w) of the tip node."""
        p = self.mbs.GetNodeOutput(self.tip_node, self.exu.OutputVariableType.Position)
        return np.array([p[0], p[2]])


def exudyn_static(nx: int, ny: int, alpha: float, steps: int, reduced: bool = True) -> dict:
    """Row of case (a) for Exudyn."""
    t0 = time.perf_counter()
    c = ExudynCantilever(nx, ny, alpha, reduced)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    ok, its = c.solve_static(steps)
    solve = time.perf_counter() - t0
    return dict(code="exudyn" if reduced else "exudyn-full", nx=nx, ny=ny, dofs=c.dofs,
                tip=c.tip(), solve_s=solve, setup_s=setup, newton_its=its, steps=steps,
                status="completed" if ok else "failed")


def exudyn_dynamic(nx: int, ny: int, alpha: float, spp: int, periods: float, rho_inf: float,
                   steps: int, modified_newton: bool) -> dict:
    """Tip history after release from the static deflection under alpha (Exudyn)."""
    T1 = 1.0 / f1_euler_bernoulli()
    t0 = time.perf_counter()
    c = ExudynCantilever(nx, ny, alpha)
    static_ok, _ = c.solve_static(steps)  # pre-deflection, written to the initial values
    for load in c.loads:
        c.mbs.SetLoadParameter(load, "loadVector", [0.0, 0.0, 0.0])
    s = c.settings()
    s.timeIntegration.numberOfSteps = int(round(spp * periods))
    s.timeIntegration.endTime = periods * T1
    s.timeIntegration.generalizedAlpha.spectralRadius = rho_inf
    s.timeIntegration.newton.useModifiedNewton = modified_newton
    s.solution.sensors.writePeriod = 0.0  # every step
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        ok = c.mbs.SolveDynamic(s)
    except c.exu.SolverError:
        ok = False
    solve = time.perf_counter() - t0
    data = c.mbs.GetSensorStoredData(c.sensor)
    it = c.mbs.sys["dynamicSolver"].it
    return dict(code="exudyn", nx=nx, ny=ny, spp=spp, dofs=c.dofs, t=data[:, 0],
                w=data[:, 3], solve_s=solve, setup_s=setup, newton_its=int(it.newtonStepsCount),
                steps=int(it.currentStepIndex),
                status="failed" if not ok else "completed" if static_ok else
                "failed: static pre-deflection")


# ## One-off JIT cost of our forms
# Every form and expression of one run (static and dynamic residuals and Jacobians, mass
# matrix, probes) compiled in a fresh process whose FFCx cache (XDG_CACHE_HOME) is empty.
def jit_cold() -> float:
    """Wall time of a tiny run of ours in a fresh process with an empty JIT cache."""
    with tempfile.TemporaryDirectory(prefix="bench_exudyn_ffcx_") as tmp:
        res = subprocess.run([sys.executable, __file__, "--jit-worker"],
                             env=child_env(XDG_CACHE_HOME=tmp),
                             capture_output=True, text=True, check=True)
    return float(res.stdout.strip().splitlines()[-1])


# ## The three cases
def case_static(meshes, steps: int) -> list[dict]:
    ref = elastica_tip(ALPHA_STATIC)
    inext = elastica_tip(ALPHA_STATIC, extensible=False)
    print(f"(a) elastica tip (x, z)/L, P L^2/EI = {ALPHA_STATIC}: extensible {ref[0]:.9f} "
          f"{ref[1]:.9f}, inextensible {inext[0]:.9f} {inext[1]:.9f}", flush=True)
    rows = []
    for nx, ny in meshes:
        for run in (lambda: ours_static(nx, ny, ALPHA_STATIC, steps),
                    lambda: ours_static(nx, ny, ALPHA_STATIC, steps, "reduced"),
                    lambda: exudyn_static(nx, ny, ALPHA_STATIC, steps, True),
                    lambda: exudyn_static(nx, ny, ALPHA_STATIC, steps, False)):
            r = run()
            tip = r.pop("tip")
            r.update(case="static", value=tip[1], reference=ref[1],
                     error=float(np.linalg.norm(tip - ref) / ref[1]))
            rows.append(r)
            _print_row(r)
    return rows


def case_linear(grid, periods: float, rho_inf: float, steps: int) -> list[dict]:
    f_ref = f1_euler_bernoulli()
    print(f"(b1) Euler-Bernoulli f1 = {f_ref:.9f} Hz", flush=True)
    rows = []
    for (nx, ny), spp in grid:
        for r in (ours_dynamic(nx, ny, ALPHA_LINEAR, spp, periods, rho_inf, steps),
                  exudyn_dynamic(nx, ny, ALPHA_LINEAR, spp, periods, rho_inf, steps, True)):
            f = crossing_frequency(r.pop("t"), r.pop("w"))
            r.update(case="vibration-linear", value=f, reference=f_ref,
                     error=abs(f / f_ref - 1.0))
            rows.append(r)
            _print_row(r)
    return rows


def case_nonlinear(grid, reference_run, rho_inf: float, steps: int,
                   predictor: str) -> list[dict]:
    (nx_ref, ny_ref), spp_ref = reference_run
    ref = ours_dynamic(nx_ref, ny_ref, ALPHA_STATIC, spp_ref, 1.0, rho_inf, steps, predictor)
    scale = np.abs(ref["w"]).max()
    print(f"(b2) reference: ours {nx_ref} x {ny_ref}, {spp_ref} steps per period, "
          f"{ref['solve_s']:.1f} s, max |w| = {scale:.6f} m", flush=True)
    rows = []
    for (nx, ny), spp in grid:
        for r in (ours_dynamic(nx, ny, ALPHA_STATIC, spp, 1.0, rho_inf, steps, predictor),
                  ours_dynamic(nx, ny, ALPHA_STATIC, spp, 1.0, rho_inf, steps, predictor,
                               "reduced"),
                  exudyn_dynamic(nx, ny, ALPHA_STATIC, spp, 1.0, rho_inf, steps, False)):
            t, w = r.pop("t"), r.pop("w")
            err = np.abs(w - np.interp(t, ref["t"], ref["w"])).max() / scale
            complete = r["status"] == "completed" and t[-1] > 0.999 / f1_euler_bernoulli()
            r.update(case="vibration-nonlinear", value=w[-1], reference=float(
                np.interp(t[-1], ref["t"], ref["w"])), error=err if complete else np.nan)
            rows.append(r)
            _print_row(r)
    return rows


# ## Output
def _print_row(r: dict, header: bool = False) -> None:
    cols = [("case", 19), ("code", 11), ("nx", 3), ("ny", 3), ("spp", 4), ("dofs", 5),
            ("error", 9), ("solve_s", 8), ("setup_s", 8), ("newton_its", 10), ("status", 9)]
    if header:
        print("  ".join(f"{c:>{w}s}" for c, w in cols))
        return
    cells = []
    for c, w in cols:
        v = r.get(c, "")
        cells.append(f"{v:>{w}.3g}" if isinstance(v, float) else f"{str(v):>{w}s}")
    print("  ".join(cells), flush=True)


def write_csv(rows: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in COLUMNS})


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = [("static", "(a) static, tip load, w = 0.41 L", "|tip - elastica| / w"),
             ("vibration-linear", "(b1) free vibration, linear limit", "|f1 / f1_EB - 1|"),
             ("vibration-nonlinear", "(b2) release from w = 0.41 L, 1 period",
              "max |w - w_ref| / max |w_ref|")]
    styles = {"ours": ("o-", "C0", "ours (DOLFINx, BFS 48-DOF)"),
              "ours-reduced": ("D-.", "C2", "ours, normal membrane strains at 2x2 points"),
              "exudyn": ("s--", "C3", "Exudyn ANCFThinPlate, reduced int."),
              "exudyn-full": ("^:", "C1", "Exudyn ANCFThinPlate, full 5x5 Gauss")}
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8))
    for ax, (case, title, ylabel) in zip(axes, cases):
        for code, (style, color, label) in styles.items():
            sel = [r for r in rows if r["case"] == case and r["code"] == code
                   and np.isfinite(r["error"]) and r["error"] > 0]
            static = case == "static"
            # static: one line over the meshes; dynamic: one line per mesh over the steps
            groups = [None] if static else sorted({r["nx"] for r in sel})
            for k, nx in enumerate(groups):
                pts = sorted((r["solve_s"], r["error"], r["nx"] if static else r["spp"])
                             for r in sel if static or r["nx"] == nx)
                t, e, tag = zip(*pts)
                ax.loglog(t, e, style, color=color, alpha=1.0 - 0.25 * k,
                          label=label if static else f"{label}, nx = {nx}")
                for ti, ei, ni in pts:
                    ax.annotate(str(ni), (ti, ei), fontsize=6, xytext=(3, 3),
                                textcoords="offset points")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("wall time of the solve (s), serial")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    fig.suptitle("Cantilever plate, ours vs Exudyn: error against wall time (meshes nx x nx/4; "
                 "labels: nx in (a), steps per period in (b))")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def machine() -> str:
    """CPU model, cores and load average (the machine is shared)."""
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f
                       if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}"


def main(static_meshes, linear_grid, nonlinear_grid, reference_run, periods_linear: float,
         rho_inf: float, steps: int, out: Path, jit: bool = True,
         predictor_nonlinear: str = "state") -> list[dict]:
    """Run the three cases for both codes; write the CSV and the PNG; return the rows."""
    exu = _exudyn()
    print(f"machine: {machine()}; exudyn {exu.__version__}", flush=True)
    jit_s = jit_cold() if jit else float("nan")
    print(f"our JIT compilation, cold cache (all forms of a run): {jit_s:.1f} s", flush=True)
    ours_dynamic(2, 1, ALPHA_LINEAR, 4, 0.5, rho_inf, 1)  # warm-up: kernels in the cache
    exudyn_dynamic(2, 1, ALPHA_LINEAR, 4, 0.5, rho_inf, 1, True)
    _print_row({}, header=True)
    rows = case_static(static_meshes, steps)
    rows += case_linear(linear_grid, periods_linear, rho_inf, steps)
    rows += case_nonlinear(nonlinear_grid, reference_run, rho_inf, steps, predictor_nonlinear)
    for r in rows:
        if r["code"] in OURS.values():
            r["jit_cold_s"] = jit_s
    out = Path(out)
    write_csv(rows, out / "bench_exudyn.csv")
    plot(rows, out / "bench_exudyn.png")
    print(f"wrote {out / 'bench_exudyn.csv'} and {out / 'bench_exudyn.png'}")
    return rows


def _meshes(nxs) -> list[tuple[int, int]]:
    """Square elements on the 4:1 strip: nx x max(1, nx/4)."""
    return [(nx, max(1, nx // 4)) for nx in nxs]


def from_command_line() -> None:
    """Parse the command line (rftc_fem.cli) and run the comparison."""
    p = cli.parser("Cantilever plate: our ANCF plate vs Exudyn's ObjectANCFThinPlate, error "
                   "against wall time (issue 6)", "bench_exudyn", run_directory=False)
    p.add_argument("--static-nx", type=int, nargs="+", default=[4, 8, 16, 32],
                   help="nx of the static meshes (ny = nx/4); --quick: 4 8")
    p.add_argument("--dynamic-nx", type=int, nargs="+", default=[4, 8, 16],
                   help="nx of the dynamic meshes (ny = nx/4)")
    p.add_argument("--predictor-nonlinear", choices=PREDICTORS, default="state",
                   help="our Newton start in (b2): q_n (state) or q_n + h qd_n (velocity), "
                        "which on 16 x 4 strains the stiff membrane and needs bisection "
                        "(docs/benchmarks.md)")
    p.add_argument("--spp", type=int, nargs="+", default=[25, 50],
                   help="time steps per period T1 in (b1) (from T1/100 on, Exudyn's Newton "
                        "needs ~100 iterations a step at this amplitude)")
    p.add_argument("--spp-nonlinear", type=int, nargs="+", default=[50, 100, 200],
                   help="time steps per period T1 in (b2); --quick: 50 100")
    p.add_argument("--periods-linear", type=float, default=3.0, help="periods of (b1)")
    p.add_argument("--load-steps", type=int, default=5, help="static load steps (both codes)")
    p.add_argument("--rho-inf", type=float, default=0.9, help="generalized-alpha rho_inf")
    p.add_argument("--no-jit", action="store_true", help="skip the cold-JIT measurement")
    p.add_argument("--jit-worker", action="store_true", help=argparse.SUPPRESS)
    args = cli.parse(p)
    if args.jit_worker:
        start = time.perf_counter()
        ours_dynamic(2, 1, ALPHA_LINEAR, 4, 0.5, args.rho_inf, 1)
        print(time.perf_counter() - start)
        sys.exit(0)
    cli.apply_quick(p, args, static_nx=[4, 8], dynamic_nx=[4, 8], spp_nonlinear=[50, 100],
                    periods_linear=2.0)
    if MPI.COMM_WORLD.size > 1:
        sys.exit("bench_exudyn.py compares serial runs: start it without mpirun")
    meshes = _meshes(args.dynamic_nx)
    reference = ((2 * max(args.dynamic_nx), 1), 4 * max(args.spp_nonlinear))
    main(_meshes(args.static_nx), [(m, s) for m in meshes for s in args.spp],
         [(m, s) for m in meshes for s in args.spp_nonlinear], reference, args.periods_linear,
         args.rho_inf, args.load_steps, args.out, not args.no_jit, args.predictor_nonlinear)


if __name__ == "__main__":
    cli.main(from_command_line)
