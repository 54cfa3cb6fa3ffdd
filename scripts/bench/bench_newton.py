# # Newton strategies per scene: full Newton, a Jacobian per step, a Jacobian kept across steps
#
# For each scene, its own script runs in a fresh process (forms compiled by a warm-up run) with
# `-rftc_jacobian_reuse no|step|yes` (rftc_fem/newton.py), one after the other so that the
# machine's noise hits all alike, and once more with full Newton at half the step: the
# scene's time-discretization error, the yardstick of the strategies' deviations.
#
# Per run: wall time of the time stepping (`wall_time_s`), Newton iterations and Jacobians
# per step, and the largest deviation of its probe histories from the full-Newton run
# (max over the probes of max_t |p - p_full| / max_t |p_full|). A strategy keeps the
# accuracy of the scene when that deviation is far below the time error (`dev/time error`
# << 1; the scenes' defaults in rftc_fem/deployment.py and rftc_fem/spacecraft.py are chosen
# from this table).
#
# ```
# python scripts/bench/bench_newton.py               # table + CSV in results/bench_newton
# python scripts/bench/bench_newton.py --quick       # shorter runs, the same table (< 5 min)
# python scripts/bench/bench_newton.py --scenes deployment maneuver
# ```
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from mpi4py import MPI

from rftc_fem import cli
from rftc_fem.script_runs import run_script

MODES = ("no", "step", "yes")

# scene -> (script, arguments, its default --dt (halved for the reference), t_end, quick
# t_end). The Sec. 6 plates are smooth over their whole run (no contact, no mechanism), so a
# part of it represents them; the deployment's part must include its last phase (the straight
# array held at its length, where Newton takes most iterations): to 130 s
SCENES = {
    "plate 6.1 nonlinear": ("clamped_plate_thermal.py", ["--model", "nonlinear"], 0.01, 3.0, 0.2),
    "plate 6.1 linear": ("clamped_plate_thermal.py", ["--model", "linear"], 0.01, 3.0, 0.2),
    "cantilever 6.2 nonlinear": ("cantilever_thermal.py", ["--flux", "constant", "--model",
                                                           "nonlinear"], 0.02, 30.0, 2.0),
    "cantilever 6.2 coupled": ("cantilever_thermal.py", ["--flux", "coupled", "--model",
                                                         "linear"], 0.02, 30.0, 2.0),
    "deployment": ("deploy_array.py", ["--pictures", "--write-every", "100000"], 0.05,
                   130.0, 8.0),
    "deployment, no heat": ("deploy_array.py", ["--thermal", "off", "--pictures",
                                                "--write-every", "100000"], 0.05, 130.0, 8.0),
    "deployment, mechanics only": ("deploy_array.py", ["--thermal", "off", "--contact", "off",
                                                       "--pictures", "--write-every", "100000"],
                                   0.05, 130.0, 8.0),
    "maneuver RFTC": ("maneuver.py", ["--model", "rftc", "--write-every", "100000"], 0.05,
                      60.0, 5.0),
    "satellite RFTC": ("satellite_array.py", ["--model", "rftc", "--pictures",
                                              "--write-every", "100000"], 0.05, 40.0, 5.0),
    "satellite RFTC, hub shadow": ("satellite_array.py", ["--model", "rftc", "--shadow", "on",
                                                          "--pictures", "--write-every",
                                                          "100000"], 0.05, 40.0, 5.0),
}


def run(script: str, args: list[str], out: Path, t_end: float, dt: float, mode: str) -> dict:
    """One serial run; its summary and probe history."""
    r = run_script(script, [*args, "--t-end", t_end, "--dt", dt, "-rftc_jacobian_reuse", mode],
                   out)
    return {"summary": r.summary, "probes": r.probes}


def deviation(a: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> tuple[float, str]:
    """Largest relative deviation over the probes of ``a`` from ``ref`` (ref's times) and its
    probe. Left out: the probes ``ref`` holds at round-off (|p| < 1e-12) and counts (contact
    points active or slipping: integers, which a point on the threshold changes by one)."""
    t = ref["t"]
    worst, name = 0.0, ""
    for key, y in ref.items():
        if key == "t" or key not in a or np.all(y == np.round(y)):
            continue
        scale = float(np.max(np.abs(y)))
        if not scale > 1e-12:
            continue
        d = float(np.max(np.abs(np.interp(t, a["t"], a[key]) - y))) / scale
        if d > worst:
            worst, name = d, key
    return worst, name


def main() -> None:
    p = cli.parser("Newton strategies per scene: time, iterations, deviation",
                   "bench_newton", run_directory=False)
    p.add_argument("--scenes", nargs="+", choices=tuple(SCENES), default=list(SCENES))
    args = cli.parse(p, quick={})
    if MPI.COMM_WORLD.size > 1:
        p.error("run serially: each scene is started as its own process")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for label in args.scenes:
        script, sargs, dt, t_end, t_quick = SCENES[label]
        t_end = t_quick if args.quick else t_end
        slug = label.replace(" ", "_").replace(",", "")
        run(script, sargs, out / f"{slug}_warmup", min(t_end, 0.5), dt, "no")  # JIT
        runs = {m: run(script, sargs, out / f"{slug}_{m}", t_end, dt, m) for m in MODES}
        half = run(script, sargs, out / f"{slug}_half_step", t_end, 0.5 * dt, "no")
        full = runs["no"]
        time_err, time_probe = deviation(full["probes"], half["probes"])
        for m, r in runs.items():
            s = r["summary"]
            dev, probe = deviation(r["probes"], full["probes"])
            steps = max(int(s["steps"]), 1)
            rows.append({"scene": label, "t_end_s": t_end, "mode": m,
                         "wall_s": round(float(s["wall_time_s"]), 2),
                         "speedup": round(float(full["summary"]["wall_time_s"])
                                          / float(s["wall_time_s"]), 2),
                         "its_per_step": round(s["newton_iterations"] / steps, 2),
                         "jacobians_per_step": round(s["step_cost"]["jacobians_per_step"], 2),
                         "deviation": f"{dev:.2e}", "deviation_probe": probe,
                         "time_error": f"{time_err:.2e}", "time_error_probe": time_probe,
                         "dev/time error": f"{dev / time_err:.2g}" if time_err > 0 else "nan"})
            print(" | ".join(str(v) for v in rows[-1].values()), flush=True)
    keys = list(rows[0])
    with open(out / "bench_newton.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    print("\n| " + " | ".join(keys) + " |\n|" + "---|" * len(keys))
    for r in rows:
        print("| " + " | ".join(str(r[k]) for k in keys) + " |")
    print(f"\nwritten: {out / 'bench_newton.csv'}")


if __name__ == "__main__":
    cli.main(main)
