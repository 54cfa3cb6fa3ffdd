# # Monolithic against staggered coupling on the strongly coupled scenes
#
# The monolithic solve (Eq. 69) takes the plates' positions, the temperatures, the hub and
# the multipliers in one Newton solve per step; the staggered one (`--coupling staggered`)
# solves the temperatures first with the last step's configuration, then the mechanics with
# them fixed: two smaller solves, and a thermal load one step late. Which is cheaper at equal
# error depends on how strongly the heat feeds back on the motion, so each scene where it
# does is measured: the free satellite (Sec. 7.1.1, RFTC: the incidence follows the deformed
# normal), the maneuver (Sec. 7.1.3, RFTC) and the deployment with heat and contact (Sec. 7.2).
#
# Error: max over t of |p - p_ref| / max |p_ref| for each probe, against the monolithic run on
# the same mesh at the smallest step over `--ref-factor`, so that only the time
# discretisation and the coupling differ. Wall time: the run's `wall_time_s` (forms compiled
# by a warm-up run); the two couplings at one step run side by side, so the machine's noise
# is shared by the ratio.
#
# ```
# python scripts/bench/bench_coupling.py                  # the three scenes, CSV + plot
# python scripts/bench/bench_coupling.py --scenes satellite --t-end 10
# ```
from __future__ import annotations

import csv
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from mpi4py import MPI

from rftc_fem import cli
from rftc_fem.script_runs import run_script

SCENES = {
    "satellite": {"script": "satellite_array.py", "args": ["--model", "rftc"],
                  "probes": ("P.w", "P.T1", "hub.wy"), "t_end": 30.0, "dts": (0.1, 0.05, 0.025)},
    "maneuver": {"script": "maneuver.py", "args": ["--model", "rftc"],
                 "probes": ("P.w", "P.T1"), "t_end": 30.0, "dts": (0.1, 0.05, 0.025)},
    "deployment": {"script": "deploy_array.py", "args": [],
                   "probes": ("Q.z", "P.w", "P.T1"), "t_end": 60.0, "dts": (0.1, 0.05)},
}
COMMON = ["--write-every", "100000", "--pictures"]


def run(scene: str, out: Path, t_end: float, dt: float, coupling: str) -> dict:
    """One serial run of ``scene``; its summary with the probe histories."""
    sc = SCENES[scene]
    r = run_script(sc["script"], [*sc["args"], *COMMON, "--t-end", t_end, "--dt", dt,
                                  "--coupling", coupling], out)
    return {**r.summary, "probes": r.probes}


def error(s: dict, ref: dict, probe: str) -> float:
    """max_t |p - p_ref| / max |p_ref| on the reference's times."""
    t, p = ref["probes"]["t"], ref["probes"][probe]
    q = np.interp(t, s["probes"]["t"], s["probes"][probe])
    return float(np.abs(q - p).max() / np.abs(p).max())


def bench(scene: str, out: Path, t_end: float, dts: list[float], ref_factor: float) -> list[dict]:
    sc = SCENES[scene]
    run(scene, out / "warmup", 0.2, max(dts), "staggered")        # JIT of both couplings
    run(scene, out / "warmup", 0.2, max(dts), "monolithic")
    ref = run(scene, out / "reference", t_end, min(dts) / ref_factor, "monolithic")
    print(f"{scene}: reference monolithic dt = {min(dts) / ref_factor:g} s, "
          f"{ref['wall_time_s']:.1f} s", flush=True)
    rows = []
    with ThreadPoolExecutor(max_workers=2) as pool:
        for dt in dts:
            runs = {c: pool.submit(run, scene, out / f"{c}_{dt:g}", t_end, dt, c)
                    for c in ("monolithic", "staggered")}
            for coupling, fut in runs.items():
                s = fut.result()
                r = {"scene": scene, "coupling": coupling, "dt": dt, "dofs": s["dofs"],
                     **{f"error {p}": error(s, ref, p) for p in sc["probes"]},
                     "wall_s": s["wall_time_s"], "steps": s["steps"],
                     "newton": s["newton_iterations"], "status": s["status"]}
                rows.append(r)
                print(f"  {coupling:10s} dt={dt:<6g} " + " ".join(
                    f"{p}={r[f'error {p}']:.2e}" for p in sc["probes"])
                    + f" wall={r['wall_s']:6.1f} s newton={r['newton']}", flush=True)
    return rows


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(5 * len(scenes), 4), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        probe = SCENES[scene]["probes"][0]
        for coupling, style in (("monolithic", "o-"), ("staggered", "s--")):
            rr = sorted((r for r in rows if r["scene"] == scene and r["coupling"] == coupling),
                        key=lambda r: r["wall_s"])
            ax.loglog([r["wall_s"] for r in rr], [r[f"error {probe}"] for r in rr], style,
                      label=coupling)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel(f"max |p - p_ref| / max |p_ref| ({probe})")
        ax.set_title(scene)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = cli.parser("Monolithic against staggered coupling on the coupled scenes",
                   "bench_coupling", run_directory=False)
    p.add_argument("--scenes", nargs="+", choices=tuple(SCENES), default=list(SCENES))
    p.add_argument("--t-end", type=cli.positive, default=None,
                   help="end time (s) of every run (default: each scene's, 30 s or 60 s)")
    p.add_argument("--ref-factor", type=cli.positive, default=4.0,
                   help="reference step: the smallest step over this factor")
    args = cli.parse(p)
    if MPI.COMM_WORLD.size > 1:
        p.error("run serially: each case is started as its own process")
    out = Path(args.out)
    rows = []
    for scene in args.scenes:
        sc = SCENES[scene]
        rows += bench(scene, out / scene, args.t_end or sc["t_end"], list(sc["dts"]),
                      args.ref_factor)
    plot(rows, out / "coupling.png")
    fields = list(dict.fromkeys(k for r in rows for k in r))
    with open(out / "coupling.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    print("| scene | coupling | dt (s) | errors | wall (s) | Newton its |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        errs = ", ".join(f"{k[6:]} {v:.2e}" for k, v in r.items() if k.startswith("error "))
        print(f"| {r['scene']} | {r['coupling']} | {r['dt']:g} | {errs} | {r['wall_s']:.1f} | "
              f"{r['newton']} |")


if __name__ == "__main__":
    cli.main(main)
