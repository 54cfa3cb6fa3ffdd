# # Work-precision of whole scenes: the satellite (Sec. 7.1.1) and the deployment (Sec. 7.2)
#
# Each run is the scene's own script in a fresh process (forms compiled by a warm-up run, so
# no JIT time is counted); wall time is the run's `wall_time_s` (time stepping + output).
# Error: max over t of |p - p_ref| / max |p_ref| for the scene's probe (satellite: P.w, the
# free corner's deflection in the hub frame; deployment: Q.z, the height of hinge h_3) and
# for its temperature gradient (P.T1; Q.T1), against a reference run on a mesh twice as fine
# with a step `--ref-factor` times the smallest one. Swept: meshes, fixed steps, rho_inf, and
# the adaptive step (`--tol`, whose estimate covers the plate, the hub and the temperatures).
#
# Explicit RK4 is compared on the coupled cantilever (scripts/bench/bench_work_precision.py):
# the hub's and the joints' multipliers make these scenes index-3 DAEs, which an explicit
# method cannot integrate without a constraint stabilization we do not build. The staggered
# coupling is compared on these scenes by scripts/bench/bench_coupling.py.
#
# ```
# python scripts/bench/bench_work_precision_scenes.py               # both scenes, CSV + plots
# python scripts/bench/bench_work_precision_scenes.py --quick       # < 5 min, same table shape
# python scripts/bench/bench_work_precision_scenes.py --scenes satellite
# python scripts/bench/bench_work_precision_scenes.py --scenes deployment --t-end 200 \
#     --meshes 4x2 --ref-mesh 4x2 --dts 0.2 0.05 --tols 1e-3 --rho-infs 0.6 \
#     --error-until 60                          # the time error, before the dead point
# ```
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from mpi4py import MPI

from rftc_fem import cli
from rftc_fem.script_runs import run_script


SCENES = {
    "satellite": {"script": "satellite_array.py", "probe": "P.w", "temperature": "P.T1",
                  "args": ["--model", "rftc", "--pictures", "--write-every", "100000"],
                  "meshes": [(8, 1), (16, 2)], "ref_mesh": (32, 4)},
    "deployment": {"script": "deploy_array.py", "probe": "Q.z", "temperature": "Q.T1",
                   "args": ["--thermal", "on", "--contact", "on", "--pictures",
                            "--write-every", "100000"],
                   "meshes": [(2, 2), (4, 2)], "ref_mesh": (8, 4)},
}


def run(scene: str, out: Path, t_end: float, nx: int, ny: int, dt: float,
        rho_inf: float, tol: float | None = None) -> dict:
    """One serial run; returns its summary with the probe history."""
    sc = SCENES[scene]
    args = [*sc["args"], "--t-end", t_end, "--dt", dt, "--nx", nx, "--ny", ny,
            "--rho-inf", rho_inf, *(["--tol", tol] if tol is not None else [])]
    r = run_script(sc["script"], args, out)
    return {**r.summary, "t": r.probes["t"], "p": r.probes[sc["probe"]],
            "T": r.probes[sc["temperature"]]}


def error(s: dict, ref: dict, key: str = "p", until: float = np.inf) -> float:
    """max |s - ref| / max |ref| over t <= ``until`` (NaN for a reference that stays 0 there,
    e.g. T1 in the shadow)."""
    m = ref["t"] <= until
    scale = np.abs(ref[key][m]).max()
    return float(np.abs(np.interp(ref["t"][m], s["t"], s[key]) - ref[key][m]).max() / scale) \
        if scale > 0 else float("nan")


def bench(scene: str, out: Path, t_end: float, dts: list[float], tols: list[float],
          rho_infs: list[float], ref_factor: float, meshes: list[tuple[int, int]] | None = None,
          ref_mesh: tuple[int, int] | None = None, until: float = np.inf) -> list[dict]:
    """The scene's rows; ``meshes``, ``ref_mesh``: instead of the scene's (the reference on
    a benchmarked mesh measures the time error alone); ``until``: the errors' window ends
    there ."""
    sc = {**SCENES[scene], **({"meshes": meshes} if meshes else {}),
          **({"ref_mesh": ref_mesh} if ref_mesh else {})}
    run(scene, out / "warmup", 0.2, *sc["meshes"][0], max(dts), 0.6)  # JIT compile
    ref = run(scene, out / "reference", t_end, *sc["ref_mesh"], min(dts) / ref_factor, 0.6)
    print(f"{scene}: reference {sc['ref_mesh']} dt = {min(dts) / ref_factor:g} s, "
          f"{ref['wall_time_s']:.1f} s", flush=True)
    rows = []

    def add(method, mesh, dt, rho_inf, tol=None):
        tag = f"{method}_{mesh[0]}x{mesh[1]}_{dt:g}_{rho_inf:g}_{tol}"
        s = run(scene, out / tag, t_end, *mesh, dt, rho_inf, tol)
        ok = s["status"] == "completed"
        r = {"scene": scene, "method": method, "mesh": f"{mesh[0]}x{mesh[1]}", "dt": dt,
             "tol": tol, "rho_inf": rho_inf, "dofs": s["dofs"],
             "error": error(s, ref, until=until) if ok else float("nan"),
             "error_T1": error(s, ref, "T", until) if ok else float("nan"),
             "wall_s": s["wall_time_s"],
             "steps": s["steps"], "rejected": s["rejected_steps"],
             "newton": s["newton_iterations"], "status": s["status"]}
        rows.append(r)
        print(f"  {method:9s} {r['mesh']:>5s} dt={dt:<7g} tol={str(tol):7s} "
              f"rho_inf={rho_inf:<4g} error={r['error']:.3e} T1={r['error_T1']:.3e} "
              f"wall={r['wall_s']:7.1f} s "
              f"steps={r['steps']}", flush=True)

    for mesh in sc["meshes"]:
        for dt in dts:
            add("fixed", mesh, dt, 0.6)
    fine = sc["meshes"][-1]
    mid = sorted(dts)[len(dts) // 2]
    for rho in rho_infs:
        if rho != 0.6:
            add("fixed", fine, mid, rho)
    for tol in tols:
        add("adaptive", fine, max(dts), 0.6, tol)
    return rows


def plot(rows: list[dict], scene: str, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.5))
    groups = {}
    for r in rows:
        if np.isfinite(r["error"]):
            key = f"{r['method']} {r['mesh']}" + (f" rho_inf={r['rho_inf']:g}"
                                                   if r["rho_inf"] != 0.6 else "")
            groups.setdefault(key, []).append(r)
    for key, rr in groups.items():
        rr.sort(key=lambda r: r["wall_s"])
        ax.loglog([r["wall_s"] for r in rr], [r["error"] for r in rr], "o-", label=key)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel(f"max |p - p_ref| / max |p_ref| ({SCENES[scene]['probe']})")
    ax.set_title(f"Work-precision: {scene}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = cli.parser("Work-precision of the satellite and deployment scenes",
                   "bench_work_precision_scenes", t_end=20.0, run_directory=False)
    p.add_argument("--scenes", nargs="+", choices=tuple(SCENES), default=list(SCENES))
    p.add_argument("--dts", type=cli.positive, nargs="+", default=[0.2, 0.1, 0.05])
    p.add_argument("--tols", type=cli.positive, nargs="+", default=[1e-3, 1e-4, 1e-5])
    p.add_argument("--rho-infs", type=cli.unit_interval, nargs="+", default=[0.6, 0.9, 0.0])
    p.add_argument("--ref-factor", type=cli.positive, default=4.0)
    p.add_argument("--meshes", type=cli.mesh_size, nargs="+", default=None, metavar="NXxNY",
                   help="meshes (default: the scene's)")
    p.add_argument("--error-until", type=cli.positive, default=None, metavar="T",
                   help="measure the errors over t <= T s only (default: the whole run)")
    p.add_argument("--ref-mesh", type=cli.mesh_size, default=None, metavar="NXxNY",
                   help="the reference's mesh (default: the scene's, twice the finest)")
    args = cli.parse(p, quick=dict(t_end=4.0, dts=[0.2, 0.1], tols=[1e-3], rho_infs=[0.6, 0.9]))
    if MPI.COMM_WORLD.size > 1:
        p.error("run serially: each case is started as its own process")
    out = Path(args.out)
    rows = []
    for scene in args.scenes:
        rs = bench(scene, out / scene, args.t_end, args.dts, args.tols, args.rho_infs,
                   args.ref_factor, args.meshes, args.ref_mesh,
                   np.inf if args.error_until is None else args.error_until)
        plot(rs, scene, out / f"work_precision_{scene}.png")
        rows += rs
    with open(out / "work_precision_scenes.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("| scene | method | mesh | dt | tol | rho_inf | error | T1 error | wall (s) | steps |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scene']} | {r['method']} | {r['mesh']} | {r['dt']:g} | {r['tol']} | "
              f"{r['rho_inf']:g} | {r['error']:.2e} | {r['error_T1']:.2e} | {r['wall_s']:.1f} | "
              f"{r['steps']} |")


if __name__ == "__main__":
    cli.main(main)
