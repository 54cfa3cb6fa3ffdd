# # Cost of a time step, part by part, for each scene (issue 6)
#
# Runs each scene's own script for a short time (a fresh process each, forms compiled
# beforehand by a warm-up run so JIT time is excluded) and reads the time breakdown that
# `run_scene` writes into summary.json (`rftc_fem/profiling.py`): Jacobian and residual
# assembly (DOLFINx + global terms), contact, LU factorization, back solves, shadowing,
# output. A part a scene does not model does not appear -- it costs nothing.
#
# Yardstick: a step against one Jacobian assembly + one LU factorization of the same system
# (`ratio`); with full Newton that ratio is about the Newton iterations per step, plus what
# the residual evaluations, contact and output add.
#
# ```
# python scripts/bench/bench_step_cost.py            # table + CSV in results/bench_step_cost
# python scripts/bench/bench_step_cost.py --quick    # shorter runs, the same table (< 5 min)
# ```
from __future__ import annotations

import csv
from pathlib import Path

from mpi4py import MPI

from rftc_fem import cli
from rftc_fem.script_runs import run_script

PARTS = ("assemble_jacobian", "assemble_residual", "contact", "factorization", "back_solve",
         "shadow", "output")

# scene label -> (script, arguments); t_end is appended
SCENES = {
    "satellite RFC (hub + array, no heat)": ("satellite_array.py",
                                             ["--model", "rfc", "--pictures"]),
    "satellite RFTC": ("satellite_array.py", ["--model", "rftc", "--pictures"]),
    "cantilever RFTC coupled (Sec. 6.2)": ("cantilever_thermal.py", ["--flux", "coupled"]),
    "deployment, thermal off, contact off": (
        "deploy_array.py", ["--thermal", "off", "--contact", "off", "--pictures"]),
    "deployment, thermal on (shadow), contact off": (
        "deploy_array.py", ["--thermal", "on", "--contact", "off", "--pictures"]),
    "deployment, thermal on, contact on": (
        "deploy_array.py", ["--thermal", "on", "--contact", "on", "--pictures"]),
}


def run_one(script: str, args: list[str], t_end: float, out: Path) -> dict:
    """Run a scene script serially; return its summary."""
    return run_script(script, [*args, "--t-end", t_end], out).summary


def row(label: str, s: dict) -> dict:
    """One table row: per-step times of each part and the yardstick ratio."""
    parts, steps = s["timings_rank0"], max(s["steps"], 1)
    r = {"scene": label, "dofs": s["dofs"], "steps": s["steps"],
         "newton_per_step": s["newton_iterations"] / steps,
         "step_ms": 1e3 * s["step_cost"]["step_s"],
         "assembly_plus_lu_ms": 1e3 * s["step_cost"]["assembly_plus_lu_s"],
         "ratio": s["step_cost"]["ratio"]}
    for p in PARTS:
        r[f"{p}_ms"] = 1e3 * parts[p]["time_s"] / steps if p in parts else 0.0
    return r


def main() -> None:
    p = cli.parser("Cost of a time step, part by part, per scene", "bench_step_cost",
                   run_directory=False)
    p.add_argument("--t-end", type=cli.positive, default=5.0, help="simulated time per scene (s)")
    args = cli.parse(p, quick=dict(t_end=1.0))
    if MPI.COMM_WORLD.size > 1:
        p.error("run serially: each scene is started as its own process")
    out = Path(args.out)
    rows = []
    for k, (label, (script, sargs)) in enumerate(SCENES.items()):
        run_one(script, sargs, 0.1, out / f"warmup{k}")  # compile forms (FFCx cache)
        s = run_one(script, sargs, args.t_end, out / f"scene{k}")
        rows.append(row(label, s))
        print(f"{label}: {rows[-1]['step_ms']:.1f} ms/step", flush=True)
    keys = list(rows[0])
    with open(out / "step_cost.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    head = ["scene", "dofs", "Newton/step", "step ms", "jac asm", "res asm", "(contact)",
            "LU", "back solve", "shadow", "output", "asm+LU ms", "ratio"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        vals = [r["scene"], str(r["dofs"]), f"{r['newton_per_step']:.2f}", f"{r['step_ms']:.1f}"]
        vals += [f"{r[f'{q}_ms']:.1f}" for q in PARTS]
        vals += [f"{r['assembly_plus_lu_ms']:.2f}", f"{r['ratio']:.1f}"]
        print("| " + " | ".join(vals) + " |")
    print(f"(per step, ms; contact is part of both assemblies; CSV: {out / 'step_cost.csv'})")


if __name__ == "__main__":
    cli.main(main)
