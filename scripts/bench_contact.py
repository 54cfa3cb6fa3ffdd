# # Contact cost in the deployment, this checkout against another commit (issue 14)
#
# The Sec. 7.2 deployment with contact and heat on (deploy_array.py's defaults: 4x2 cells
# per panel, Q2 temperatures, dt = 0.05 s) is run for --t-end simulated seconds by this
# checkout and by the tree of --baseline (exported with `git archive`), alternately, each in
# a fresh process (forms compiled by a first short run), so that the machine's load falls on
# both alike. Per step: wall time, contact time (search, projection, law, Jacobian blocks),
# LU factorization (PETSc PCSetUp), the assemblies; the Jacobian's stored and non-zero
# entries at the end; the probe histories of the two, compared (max |difference| / max
# |value| of each probe).
#
# ```
# python scripts/bench_contact.py                       # against c171333, 2 s, table + CSV
# python scripts/bench_contact.py --baseline HEAD~3 --t-end 5 --repeat 3
# python scripts/bench_contact.py --quick               # 2x2 cells, dt = 0.1 (< 3 min)
# ```
from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PARTS = ("contact", "factorization", "assemble_jacobian", "assemble_residual")


def worker(args: argparse.Namespace) -> None:
    """Run the scene with the rftc_fem on PYTHONPATH; write per-step costs and probes."""
    tree = Path(os.environ["PYTHONPATH"].split(os.pathsep)[0])
    sys.path.insert(0, str(tree / "scripts"))
    import satellite_array as sa
    from mpi4py import MPI
    from petsc4py import PETSc

    from rftc_fem import cli, profiling
    from rftc_fem.deployment import ArrayGeometry, deployment
    from rftc_fem.thermal import Sun

    p = cli.parser("worker", "bench_contact_worker", t_end=args.t_end, dt=args.dt)
    sa.add_arguments(p)
    p.set_defaults(length=5.0, width=1.0, solar_angle=0.0)
    sargs = p.parse_args([])
    plate_mat, heat_mat = sa.materials(sargs)
    geo = ArrayGeometry(length=5.0, width=1.0, n_panels=4, theta0=np.deg2rad(2.0))
    scene = deployment(MPI.COMM_WORLD, plate_mat, heat_mat, model="rftc",
                       sun=Sun(sargs.solar_flux, 0.0), geometry=geo, nx=args.nx, ny=2,
                       contact=True, temperature_space=args.temperature_space)
    sim = scene.simulation
    rows = []

    def record(t):
        rows.append([t, *scene.sample().values()])

    sim.after_step.append(record)
    profiling.start()
    before = profiling.breakdown()
    stats = sim.run(0.0, args.t_end, args.dt)
    parts = profiling.since(before)
    A = sim.system.A
    _, _, vals = A.getValuesCSR()
    out = {"status": stats.status, "steps": stats.steps, "wall_s": stats.wall_time_s,
           "newton": stats.newton_iterations, "dofs": scene.dofs,
           "stored": int(A.getInfo(PETSc.Mat.InfoType.LOCAL)["nz_used"]),
           "nonzero": int(np.count_nonzero(vals)),
           "matrix_builds": getattr(sim.system, "matrix_builds", 1),
           "parts": {k: parts.get(k, {"time_s": 0.0, "count": 0}) for k in PARTS},
           "probe_names": ["t", *scene.probe_names], "probes": rows}
    Path(args.out).write_text(json.dumps(out))


def run(tree: Path, args: argparse.Namespace, out: Path, t_end: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--out", str(out),
           "--t-end", str(t_end), "--dt", str(args.dt), "--nx", str(args.nx),
           "--temperature-space", args.temperature_space]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=tree)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} (tree {tree}) failed:\n{proc.stderr[-3000:]}")
    return json.loads(out.read_text())


def per_step(r: dict) -> dict:
    steps = max(r["steps"], 1)
    row = {"step_ms": 1e3 * r["wall_s"] / steps, "newton_per_step": r["newton"] / steps,
           "stored": r["stored"], "nonzero": r["nonzero"], "matrix_builds": r["matrix_builds"]}
    for k in PARTS:
        row[f"{k}_ms"] = 1e3 * r["parts"][k]["time_s"] / steps
    c = r["parts"]["factorization"]["count"]
    row["lu_each_ms"] = 1e3 * r["parts"]["factorization"]["time_s"] / c if c else 0.0
    return row


def probe_difference(a: dict, b: dict) -> tuple[float, str, float]:
    """Largest max|a - b| / max|a| over the probes (and which); probes that vanish (max|a|
    < 1e-12, e.g. v by symmetry) are compared absolutely: their largest max|a - b|."""
    pa, pb = np.array(a["probes"], float), np.array(b["probes"], float)
    if pa.shape != pb.shape or not np.allclose(pa[:, 0], pb[:, 0], rtol=0, atol=1e-12):
        return np.inf, "different steps", np.inf
    worst, name, zero = 0.0, "", 0.0
    for j, n in enumerate(a["probe_names"][1:], start=1):
        scale, d = np.abs(pa[:, j]).max(), np.abs(pa[:, j] - pb[:, j]).max()
        if scale < 1e-12:
            zero = max(zero, d)
        elif d / scale > worst:
            worst, name = d / scale, n
    return worst, name, zero


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--baseline", default="c171333", help="commit to compare with")
    p.add_argument("--t-end", type=float, default=2.0, help="simulated time (s)")
    p.add_argument("--dt", type=float, default=0.05)
    p.add_argument("--nx", type=int, default=4)
    p.add_argument("--temperature-space", default="Q2")
    p.add_argument("--repeat", type=int, default=2, help="runs of each (min time is kept)")
    p.add_argument("--quick", action="store_true", help="2x2 cells, dt = 0.1, Q1, 1 s")
    p.add_argument("--out", default="results/bench_contact")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args, rest = p.parse_known_args()
    if rest:   # the project's one-line refusal (rftc_fem.cli is the baseline's in a worker)
        print(f"{Path(sys.argv[0]).name}: error: unrecognized argument {rest[0]!r}",
              file=sys.stderr)
        sys.exit(2)
    if args.worker:
        worker(args)
        return
    if args.quick:
        args.t_end, args.dt, args.nx, args.temperature_space = 1.0, 0.1, 2, "Q1"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="bench_contact_") as tmp:
        base = Path(tmp) / "baseline"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        trees = {f"baseline {args.baseline}": base, "this checkout": ROOT}
        results: dict[str, list[dict]] = {k: [] for k in trees}
        for label, tree in trees.items():   # compile forms, start caches
            run(tree, args, Path(tmp) / "warmup.json", 2 * args.dt)
        for k in range(args.repeat):
            for label, tree in trees.items():
                results[label].append(run(tree, args, Path(tmp) / f"{k}.json", args.t_end))
                print(f"{label}, run {k + 1}: {per_step(results[label][-1])['step_ms']:.1f} "
                      "ms/step", flush=True)
    rows = []
    for label, runs in results.items():
        steps = [per_step(r) for r in runs]
        best = {key: min(s[key] for s in steps) for key in steps[0]}
        rows.append({"variant": label, "steps": runs[0]["steps"], "dofs": runs[0]["dofs"],
                     **best})
    (b_label, b_runs), (n_label, n_runs) = results.items()
    diff, which, zero = probe_difference(b_runs[0], n_runs[0])
    with open(out / "bench_contact.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    head = ["variant", "Newton/step", "step ms", "contact ms", "LU ms", "(one LU)", "Jacobian asm",
            "residual asm", "stored", "non-zero", "matrix builds"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows + [{"variant": "ratio baseline / this", **{
            k: rows[0][k] / rows[1][k] if rows[1][k] else np.nan
            for k in rows[0] if k not in ("variant", "steps", "dofs")}}]:
        vals = [r["variant"], f"{r['newton_per_step']:.2f}", f"{r['step_ms']:.1f}",
                f"{r['contact_ms']:.1f}", f"{r['factorization_ms']:.1f}",
                f"{r['lu_each_ms']:.2f}", f"{r['assemble_jacobian_ms']:.1f}",
                f"{r['assemble_residual_ms']:.1f}", f"{r['stored']:.4g}", f"{r['nonzero']:.4g}",
                f"{r['matrix_builds']:.3g}"]
        print("| " + " | ".join(vals) + " |")
    print(f"({rows[0]['dofs']} DOFs, {rows[0]['steps']} steps of {args.dt} s, per step, ms; "
          f"min of {args.repeat} runs; CSV: {out / 'bench_contact.csv'})")
    print(f"probes, {b_label} vs {n_label}: max |difference| / max |value| = {diff:.2e} "
          f"({which}); vanishing probes differ by <= {zero:.1e}")


if __name__ == "__main__":
    main()
