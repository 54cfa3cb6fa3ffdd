# # Peer benchmark at the scene level: the RFC maneuver of Sec. 7.1.3, ours against Exudyn
#
# The mechanics of the RFC satellite (issue 14, "peers at the scene level"): the Table 1
# array, 8 m x 1 m x 0.01 m, clamped to the hub face x = 1 m, the hub's attitude prescribed
# by Eq. (54) (omega_y rises smoothly to pi/50 rad/s over t_s = t_b/8 = 25 s, then stays),
# no heat (RFC), no structural damping (Exudyn's thin plate has none). The array swings
# through a large overall rotation and bends under the Euler and centrifugal loads.
#
# - Ours: `scripts/maneuver.py --model rfc --damping 0`, the scene as a user runs it (the hub
#   a prescribed rigid body, the clamp by multipliers); time = the run's `wall_time_s` (the
#   time loop with the probes written every step, no field output), forms compiled by a
#   warm-up run beforehand; also as `ours-reduced`, with `--membrane reduced` (the array's
#   normal membrane strains at 2x2 points: no membrane locking on the coarse meshes).
# - Exudyn: `ObjectANCFThinPlate` on `shells.ShellMesh` (NodePointSlope12: r, r_x, r_y);
#   the root nodes' 9 coordinates held by CoordinateConstraints whose offsets are the rigid
#   clamp's displacement A(beta(t)) v - v (v: the node's reference position or slope, A the
#   hub's rotation, beta of Eq. 54; Python offset user functions); generalized-alpha with
#   the same rho_inf, its sparse LU (EigenSparse), one thread, modified Newton (its default);
#   time = `SolveDynamic`. Its Newton is converged by the size of the increment
#   (`newton.residualMode = 1`, below `--exudyn-atol`, its default tolerance 1e-10 m): by
#   the residual (its default mode) it never finishes this scene, because the residual's
#   round-off floor rises with the motion (5e-10 in the first step, 2e-8 in the second)
#   above any fixed tolerance, and Newton restarts and halves the step without end.
#
# Error: max over t of |w_P - w_ref| / max |w_ref|, w_P the free corner's deflection in the
# hub frame (Eq. 53), against ours on a mesh twice as fine as the finest benchmarked one
# with a step 4 times smaller than the smallest. Both plates are Kirchhoff plates of the
# same material with Green-Lagrange membrane strain; they converge to the same solution.
#
# ```
# python scripts/bench/bench_exudyn_maneuver.py            # the table of docs/benchmarks.md
# python scripts/bench/bench_exudyn_maneuver.py --quick    # < 3 min
# ```
#
# Writes `DIR/bench_exudyn_maneuver.csv` and `DIR/bench_exudyn_maneuver.png` (error against
# wall time). Needs the optional package exudyn (`pip install -e .[bench]`).
from __future__ import annotations

import csv
import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from rftc_fem import cli
from rftc_fem.rigid import CardanFrame
from rftc_fem.script_runs import run_script
from rftc_fem.spacecraft import maneuver_angle
from rftc_fem.tables import TABLE1

T_B = 200.0                          # the maneuver of Sec. 7.1.3; t_s = t_b / 8
HUB_HALF = 0.5 * TABLE1["hub_size"]  # the array's root on the hub face x = 1 m
RHO_INF = 0.6                        # the scenes' default
OURS = {"full": "ours", "reduced": "ours-reduced"}  # our code's name per membrane rule


def ours(out: Path, nx: int, ny: int, dt: float, t_end: float,
         membrane: str = "full") -> dict:
    """One run of scripts/maneuver.py (RFC, no damping; ``membrane``: the array's membrane
    rule, code "ours" or "ours-reduced"): wall time and P.w history."""
    code = OURS[membrane]
    r = run_script("maneuver.py", ["--model", "rfc", "--damping", 0, "--nx", nx, "--ny", ny,
                                   "--dt", dt, "--t-end", t_end, "--t-b", T_B,
                                   "--rho-inf", RHO_INF, "--membrane", membrane, "--pictures",
                                   "--write-every", 10**6], out / f"{code}_{nx}x{ny}_{dt:g}")
    s = r.summary
    return dict(code=code, nx=nx, ny=ny, dt=dt, dofs=s["dofs"], t=r.probes["t"],
                w=r.probes["P.w"], solve_s=s["wall_time_s"], steps=s["steps"],
                newton_its=s["newton_iterations"], status=s["status"])


def exudyn_run(nx: int, ny: int, dt: float, t_end: float, atol: float) -> dict:
    """The same maneuver in Exudyn (module header) with Newton's tolerance ``atol`` (m) on
    the increment: wall time and P.w history."""
    import exudyn as exu
    from exudyn.itemInterface import (CoordinateConstraint, MarkerNodeCoordinate,
                                      NodePointGround, SensorNode)
    from exudyn.shells import ShellMesh
    t0 = time.perf_counter()
    L, b, x0 = TABLE1["length"], TABLE1["width"], HUB_HALF
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    mesh = ShellMesh(vertices=[[x0, -0.5 * b, 0], [x0 + L, -0.5 * b, 0],
                               [x0 + L, 0.5 * b, 0], [x0, 0.5 * b, 0]],
                     numberOfElementsX=nx, numberOfElementsY=ny, youngsModulus=TABLE1["E"],
                     poissonsRatio=TABLE1["nu"], density=TABLE1["rho"],
                     thickness=TABLE1["thickness"])
    mesh.CreateANCFThinPlateElements(mbs, useReducedOrderIntegration=1)
    frame = CardanFrame()

    def rotation(t: float) -> np.ndarray:
        return frame.matrix(np.array([0.0, maneuver_angle(t, T_B), 0.0]))

    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    m_ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))
    probe = np.pi / 3.0   # a test angle: which offsets move at all under A(beta)
    for node in mesh.boundaryNodeNumbers["left"]:
        ref = np.asarray(mbs.GetNode(node)["referenceCoordinates"], float)
        for k in range(9):
            v, c = ref[3 * (k // 3): 3 * (k // 3) + 3], k % 3
            moves = abs((frame.matrix(np.array([0.0, probe, 0.0])) @ v - v)[c]) > 1e-14
            offset = (lambda mbs_, t, item, l, v=v, c=c: float((rotation(t) @ v - v)[c])) \
                if moves else 0
            marker = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=k))
            mbs.AddObject(CoordinateConstraint(markerNumbers=[m_ground, marker],
                                               offsetUserFunction=offset))
    corner = min(mesh.boundaryNodeNumbers["right"], key=lambda n: np.linalg.norm(
        np.asarray(mbs.GetNode(n)["referenceCoordinates"][:3]) - [x0 + L, 0.5 * b, 0.0]))
    sensor = mbs.AddSensor(SensorNode(nodeNumber=corner, storeInternal=True,
                                      writeToFile=False,
                                      outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    s = exu.SimulationSettings()
    s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    s.parallel.numberOfThreads = 1
    s.solution.file.write = False
    s.timeIntegration.verboseMode = 0
    s.timeIntegration.newton.residualMode = 1      # converged by the increment (header)
    s.timeIntegration.newton.absoluteTolerance = atol
    s.timeIntegration.numberOfSteps = int(round(t_end / dt))
    s.timeIntegration.endTime = t_end
    s.timeIntegration.generalizedAlpha.spectralRadius = RHO_INF
    s.solution.sensors.writePeriod = 0.0   # every step
    dofs = len(mbs.systemData.GetODE2Coordinates()) + len(mbs.systemData.GetAECoordinates())
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        ok = mbs.SolveDynamic(s)
    except exu.SolverError:
        ok = False
    solve = time.perf_counter() - t0
    data = mbs.GetSensorStoredData(sensor)
    t = data[:, 0]
    X = np.array([x0 + L, 0.5 * b, 0.0])
    w = np.array([(rotation(ti).T @ p)[2] - X[2] for ti, p in zip(t, data[:, 1:4])])
    it = mbs.sys["dynamicSolver"].it
    return dict(code="exudyn", nx=nx, ny=ny, dt=dt, dofs=dofs, t=t, w=w, solve_s=solve,
                setup_s=setup, steps=int(it.currentStepIndex),
                newton_its=int(it.newtonStepsCount),
                status="completed" if ok and t[-1] > t_end * (1 - 1e-9) else "failed")


COLUMNS = ["code", "nx", "ny", "dt", "dofs", "error", "solve_s", "steps", "newton_its",
           "status"]


def plot(rows: list[dict], path: Path, t_end: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    for code, style in (("ours", "o-"), ("ours-reduced", "D-."), ("exudyn", "s--")):
        for k, mesh in enumerate(sorted({(r["nx"], r["ny"]) for r in rows})):
            pts = sorted((r["solve_s"], r["error"], r["dt"]) for r in rows
                         if r["code"] == code and (r["nx"], r["ny"]) == mesh
                         and np.isfinite(r["error"]))
            if pts:
                ax.loglog([p[0] for p in pts], [p[1] for p in pts], style,
                          color=f"C{k}", label=f"{code} {mesh[0]}x{mesh[1]}")
                for s_, e, dt in pts:
                    ax.annotate(f"{dt:g}", (s_, e), fontsize=6, xytext=(3, 3),
                                textcoords="offset points")
    ax.set_xlabel("wall time of the time integration (s), serial")
    ax.set_ylabel("max |w_P - w_ref| / max |w_ref|")
    ax.set_title(f"RFC maneuver (Sec. 7.1.3), first {t_end:g} s: ours vs Exudyn "
                 "(labels: dt)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = cli.parser("The RFC maneuver of Sec. 7.1.3: ours against Exudyn's thin plate, error "
                   "against wall time (issue 14)", "bench_exudyn_maneuver",
                   run_directory=False)
    p.add_argument("--t-end", type=cli.positive, default=50.0,
                   help="end of the compared window (s; the ramp ends at 25 s)")
    p.add_argument("--meshes", type=cli.mesh_size, nargs="+", default=[(8, 1), (16, 2)],
                   metavar="NXxNY",
                   help="meshes of both codes")
    p.add_argument("--dts", type=cli.positive, nargs="+", default=[0.2, 0.1, 0.05],
                   help="time steps (s) of both codes")
    p.add_argument("--exudyn-atol", type=cli.positive, default=1e-10,
                   help="Exudyn's Newton: tolerance of the increment (m; module header)")
    args = cli.parse(p, quick=dict(t_end=10.0, meshes=[(8, 1)], dts=[0.2, 0.1]))
    if MPI.COMM_WORLD.size > 1:
        sys.exit("bench_exudyn_maneuver.py compares serial runs: start it without mpirun")
    try:
        import exudyn
    except ImportError:
        sys.exit("bench_exudyn_maneuver.py needs the Python package 'exudyn' "
                 "(pip install -e .[bench])")
    out = Path(args.out)
    print(f"exudyn {exudyn.__version__}", flush=True)
    ours(out, 2, 1, 0.2, 0.4)                 # warm-up: our kernels compiled
    ours(out, 2, 1, 0.2, 0.4, "reduced")
    exudyn_run(2, 1, 0.2, 0.4, args.exudyn_atol)
    nx_ref, ny_ref = (2 * max(m[0] for m in args.meshes), 2 * max(m[1] for m in args.meshes))
    ref = ours(out, nx_ref, ny_ref, min(args.dts) / 4.0, args.t_end)
    scale = np.abs(ref["w"]).max()
    print(f"reference: ours {nx_ref}x{ny_ref}, dt {min(args.dts) / 4:g} s, "
          f"{ref['solve_s']:.1f} s, max |w_P| = {scale:.6f} m", flush=True)
    rows = []
    for nx, ny in args.meshes:
        for dt in args.dts:
            for r in (ours(out, nx, ny, dt, args.t_end),
                      ours(out, nx, ny, dt, args.t_end, "reduced"),
                      exudyn_run(nx, ny, dt, args.t_end, args.exudyn_atol)):
                t, w = r.pop("t"), r.pop("w")
                r["error"] = float(np.abs(w - np.interp(t, ref["t"], ref["w"])).max()
                                   / scale) if r["status"] == "completed" else float("nan")
                rows.append(r)
                print(f"  {r['code']:12s} {nx:3d}x{ny:<2d} dt={dt:<6g} dofs={r['dofs']:5d} "
                      f"error={r['error']:.3e} wall={r['solve_s']:7.2f} s "
                      f"newton/step={r['newton_its'] / max(r['steps'], 1):.2f} {r['status']}",
                      flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "bench_exudyn_maneuver.csv", "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        wr.writeheader()
        wr.writerows(rows)
    plot(rows, out / "bench_exudyn_maneuver.png", args.t_end)
    print("| code | mesh | dt (s) | DOFs | error | wall (s) | Newton its/step |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['code']} | {r['nx']}×{r['ny']} | {r['dt']:g} | {r['dofs']} | "
              f"{r['error']:.2e} | {r['solve_s']:.2f} | "
              f"{r['newton_its'] / max(r['steps'], 1):.2f} |")


if __name__ == "__main__":
    cli.main(main)
