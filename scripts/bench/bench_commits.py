# # Two commits side by side: ms per step of the same scenes, where the time goes, the
# # Jacobian's entries, and how far their probes differ
#
# Builds a `git worktree` of each commit (under --work, reused on a rerun; B = "." is this
# checkout as it is, uncommitted changes included), runs every scene once in each to compile
# its forms (not timed), then --repeat A/B pairs, alternating which commit goes first, so
# that the machine's load falls on both alike (with --side-by-side the two runs of a pair
# run at the same time, one per core: a machine whose speed drifts between runs, by up to
# 1.3x within minutes on some days, then slows both alike). Per scene it prints the median
# ms per step (summary.json: wall_time_s / steps) of each commit, their ratio A/B, the CPU
# ms per step (the process's user + system time less that of a 2-step run of the same scene,
# per step: a loaded machine's time slicing does not enter it) and its ratio, the Newton
# iterations and Jacobians per step, and the largest difference of the probe histories of
# the last pair (absolute, and relative to the column's largest |value|). A second table
# gives, per commit, the fastest run's ms per step in contact (search, projection, law,
# Jacobian blocks), LU factorization (PETSc PCSetUp; also per LU), the assemblies and the
# shadow (ShadowCaster.update, after each step), and for the `contact` scene the Jacobian's
# stored and non-zero entries and matrix builds at the end. Every run is a row of
# `bench_commits.csv` in --work.
#
# ```
# python scripts/bench/bench_commits.py c171333 HEAD --scene satellite --scene deploy_nocontact
# python scripts/bench/bench_commits.py c171333 HEAD --scene satellite --repeat 5 --work /tmp/ab
# python scripts/bench/bench_commits.py c171333 . --scene contact --repeat 2    # vs this checkout
# python scripts/bench/bench_commits.py c171333 . --scene contact --quick       # < 3 min
# python scripts/bench/bench_commits.py A B --scene "mine=scripts/checks/spin_up.py --quick"
# python scripts/bench/bench_commits.py A . --scene "held=scripts/deploy_array.py --t-end 118 --restart CK"
# python scripts/bench/bench_commits.py A . --scene contact --repeat 4 --side-by-side
# ```
#
# A scene may continue from a checkpoint (`--restart CK`, e.g. CK = OUT/checkpoint of
# `scripts/deploy_array.py --t-end 108 --checkpoint-every 500 --out OUT`): both commits then
# start from the same state, and the steps, iterations and parts count from it.
#
# A scene is a name from SCENES or "name=script args..." (run from the worktree's root with
# --out and --no-progress added; a script under scripts/ is looked for where that commit has
# it, in scripts/ itself or in scripts/checks/ or scripts/bench/, so one command serves
# commits from before and after scripts/ was split into these groups). `contact` is the Sec. 7.2 deployment with contact and heat
# (deploy_array.py's defaults: 4x2 cells per panel, Q2 temperatures, dt = 0.05 s, 2 s; with
# --quick 2x2 cells, Q1, dt = 0.1 s, 1 s), run by this file's worker on the commit's library
# with Table 1 of this checkout. The worktrees' forms compile into the usual FFCx cache.
from __future__ import annotations

import argparse
import csv
import json
import os
import shlex
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

from rftc_fem import cli  # the only module a worker takes from the other commit's library

SHORT_T_END = 0.1  # two steps at the scenes' dt
WORKER = "worker"  # a scene command run by this file's worker()
SCENES = {
    "satellite": "scripts/satellite_array.py --t-end 5 --nx 16 --pictures",
    "deploy_nocontact": "scripts/deploy_array.py --t-end 5 --thermal off --contact off "
                        "--pictures",
    "deploy": "scripts/deploy_array.py --t-end 2 --pictures",
    "contact": f"{WORKER} --t-end 2 --dt 0.05 --nx 4 --temperature-space Q2",
}
QUICK = {"contact": f"{WORKER} --t-end 1 --dt 0.1 --nx 2 --temperature-space Q1"}
PARTS = ("contact", "factorization", "assemble_jacobian", "assemble_residual", "shadow")


def worker(argv: list[str]) -> None:
    """The ``contact`` scene on the rftc_fem of PYTHONPATH (another commit's: only the
    library API both share); writes summary.json (with the Jacobian's entries) and
    probes.csv into --out."""
    p = argparse.ArgumentParser()
    for flag in ("--t-end", "--dt"):
        p.add_argument(flag, type=float)
    p.add_argument("--nx", type=int)
    p.add_argument("--temperature-space")
    p.add_argument("--table1", type=json.loads)
    p.add_argument("--out", type=Path)
    p.add_argument("--no-progress", action="store_true")
    a = p.parse_args(argv)
    from mpi4py import MPI
    from petsc4py import PETSc

    from forms.heat import ThermalMaterial
    from forms.plate import PlateMaterial
    from rftc_fem import profiling
    from rftc_fem import thermal
    from rftc_fem.deployment import ArrayGeometry, deployment
    dep = sys.modules["rftc_fem.deployment"]   # the module: rftc_fem exports a function of its name
    from rftc_fem.thermal import Sun

    d = a.table1
    plate_mat = PlateMaterial(E=d["E"], nu=d["nu"], rho=d["rho"], thickness=d["thickness"],
                              alpha_x=d["alpha"], alpha_y=d["alpha"], damping=d["damping"])
    heat_mat = ThermalMaterial(d["conductivity"], d["specific_heat"],
                               absorptivity_top=d["absorptivity"],
                               absorptivity_bottom=d["absorptivity"],
                               emissivity_top=d["emissivity"], emissivity_bottom=d["emissivity"],
                               reference_temperature=d["T_ref"])
    geo = ArrayGeometry(length=5.0, width=1.0, n_panels=4, theta0=np.deg2rad(2.0))
    if hasattr(dep, "ContactSettings"):   # the heat model and the contact as settings
        heat = thermal.HeatModel("rftc", heat_mat, Sun(d["S0"], 0.0),
                                 space=a.temperature_space or thermal.DEFAULT_SPACE)
        scene = deployment(MPI.COMM_WORLD, plate_mat, heat, geo, dep.ContactSettings(),
                           nx=a.nx, ny=2)
    else:                                 # commits before: one keyword per setting
        scene = deployment(MPI.COMM_WORLD, plate_mat, heat_mat, model="rftc",
                           sun=Sun(d["S0"], 0.0), geometry=geo, nx=a.nx, ny=2,
                           contact=True, temperature_space=a.temperature_space)
    sim = scene.simulation
    rows = []

    def record(t):
        values = scene.sample()    # {name: value}; a list on commits before the Model
        rows.append([t, *(values.values() if isinstance(values, dict) else values)])

    if isinstance(sim.after_step, list):
        sim.after_step.append(record)
    else:                          # commits before the Model: one after-step callable
        after = sim.after_step
        sim.after_step = lambda t: (after(t), record(t))
    profiling.start()
    before = profiling.breakdown()
    stats = sim.run(0.0, a.t_end, a.dt)
    parts = profiling.since(before)
    A = sim.system.A
    _, _, vals = A.getValuesCSR()
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "summary.json").write_text(json.dumps({
        "status": stats.status, "steps": stats.steps, "wall_time_s": stats.wall_time_s,
        "newton_iterations": stats.newton_iterations, "dofs": scene.dofs,
        "timings_rank0": parts, "stored": int(A.getInfo(PETSc.Mat.InfoType.LOCAL)["nz_used"]),
        "nonzero": int(np.count_nonzero(vals)),
        "matrix_builds": getattr(sim.system, "matrix_builds", 1)}))
    with open(a.out / "probes.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", *scene.probe_names])
        w.writerows([repr(float(v)) for v in r] for r in rows)


def worktree(repo: Path, commit: str, work: Path) -> tuple[str, Path]:
    """(full sha, path) of a detached worktree of ``commit`` under ``work``; "." is this
    checkout as it is."""
    if commit == ".":
        return "checkout", repo
    sha = subprocess.run(["git", "-C", str(repo), "rev-parse", commit], check=True,
                         capture_output=True, text=True).stdout.strip()
    path = work / f"wt-{sha[:10]}"
    if not (path / ".git").exists():
        subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", str(path), sha],
                       check=True, capture_output=True)
    return sha, path


def script_in(tree: Path, script: str) -> str:
    """``script`` (a path under scripts/) where ``tree``'s commit has it: in scripts/ or in
    scripts/checks/ or scripts/bench/ (the layouts before and after the split)."""
    if (tree / script).exists() or not script.startswith("scripts/"):
        return script
    for group in ("", "checks", "bench"):
        candidate = Path("scripts", group, Path(script).name)
        if (tree / candidate).exists():
            return candidate.as_posix()
    return script


def start(python: str, tree: Path, command: str, out: Path) -> tuple:
    """Start one scene in a worktree (its output in OUT.log beside OUT)."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    argv = [python, *shlex.split(command), "--no-progress", "--out", str(out)]
    if argv[1] == WORKER:  # Table 1 of this checkout (the other commit may have no tables.py)
        from rftc_fem.tables import TABLE1
        argv[1:2] = [str(Path(__file__).resolve()), "--worker"]
        argv += ["--table1", json.dumps(TABLE1)]
    else:
        argv[1] = script_in(tree, argv[1])
    shutil.rmtree(out, ignore_errors=True)  # a rerun with the same --work starts afresh
    out.parent.mkdir(parents=True, exist_ok=True)
    log = out.parent / f"{out.name}.log"
    with open(log, "w") as f:
        proc = subprocess.Popen(argv, cwd=tree, env=env, stdout=f, stderr=subprocess.STDOUT)
    return proc, argv, tree, out, log


def finish(job: tuple) -> tuple[dict, float]:
    """Wait for a started scene: its summary.json and the CPU seconds (user + system) of
    its whole process (start-up included)."""
    proc, argv, tree, out, log = job
    _, status, usage = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        last = (log.read_text().strip().splitlines() or ["(no output)"])[-1]
        raise RuntimeError(f"{' '.join(argv)} failed in {tree}: {last} (all of it: {log})")
    return json.loads((out / "summary.json").read_text()), usage.ru_utime + usage.ru_stime


def run(python: str, tree: Path, command: str, out: Path) -> tuple[dict, float]:
    """Run one scene in a worktree (:func:`start`, then :func:`finish`)."""
    return finish(start(python, tree, command, out))


def probe_difference(a: Path, b: Path) -> tuple[float, float, str]:
    """(max |p_a - p_b|, the same relative to max |p_a| of its column, column) over the
    probe columns both runs have, at the times both have; constraint residuals (columns
    ``*.residual``, round-off by design) are left out."""
    da = np.genfromtxt(a, delimiter=",", names=True, deletechars="")
    db = np.genfromtxt(b, delimiter=",", names=True, deletechars="")
    n = min(len(da), len(db))
    if np.max(np.abs(da["t"][:n] - db["t"][:n]), initial=0.0) > 1e-9:
        raise ValueError(f"{a} and {b} have different time steps")
    worst = (0.0, 0.0, "")
    for name in da.dtype.names:
        if name == "t" or name.endswith("residual") or name not in db.dtype.names:
            continue
        x, y = da[name][:n], db[name][:n]
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            continue
        diff = float(np.max(np.abs(x - y), initial=0.0))
        scale = float(np.max(np.abs(x), initial=0.0))
        rel = diff / max(scale, 1e-12)  # columns that stay ~0: absolute
        if rel > worst[1]:
            worst = (diff, rel, name)
    return worst


def steps_run(s: dict) -> int:
    """Steps this run took (a run restarted from a checkpoint counts from it)."""
    return s["steps"] - s.get("restart", {}).get("step", 0)


def its_per_step(s: dict) -> float:
    """Newton iterations per step of this run (the totals of a restart include the
    checkpoint's; its step_cost does not)."""
    if "newton_iterations_per_step" in s.get("step_cost", {}):
        return s["step_cost"]["newton_iterations_per_step"]
    return s["newton_iterations"] / s["steps"]


def part_ms(s: dict) -> dict:
    """ms per step in each of PARTS (summary.json's timings_rank0) and per LU."""
    steps, t = max(steps_run(s), 1), s["timings_rank0"]
    row = {f"{k}_ms": 1e3 * t.get(k, {}).get("time_s", 0.0) / steps for k in PARTS}
    lu = t.get("factorization", {})
    row["lu_each_ms"] = 1e3 * lu.get("time_s", 0.0) / lu["count"] if lu.get("count") else 0.0
    return row


def main() -> None:
    p = cli.Parser(description="Two commits side by side: ms/step and probe differences of "
                               "the same scenes",
                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("a", help="commit A (e.g. the baseline)")
    p.add_argument("b", help='commit B ("." : this checkout as it is)')
    p.add_argument("--scene", action="append", default=None,
                   help=f"scene name ({', '.join(SCENES)}) or name=command; repeatable")
    p.add_argument("--repeat", type=int, default=3, help="A/B pairs per scene")
    p.add_argument("--work", type=Path, default=Path("/tmp/bench_commits"),
                   help="worktrees, runs and the CSV")
    p.add_argument("--python", default=sys.executable, help="interpreter for the scenes")
    p.add_argument("--side-by-side", action="store_true",
                   help="run the A and B of each pair at the same time, one per core (a "
                        "machine whose speed drifts from run to run slows both alike)")
    p.add_argument("--quick", action="store_true",
                   help=f"the quick variant of the scenes that have one ({', '.join(QUICK)})")
    args, rest = p.parse_known_args()
    if rest:
        p.error(f"unrecognized argument {rest[0]!r}")
    if args.repeat < 1:
        p.error("--repeat must be >= 1")
    scenes = {}
    for s in args.scene or ["satellite", "deploy_nocontact"]:
        name, _, cmd = s.partition("=")
        if not cmd and name not in SCENES:
            p.error(f"unknown scene {name!r}: one of {', '.join(SCENES)} or name=command")
        scenes[name] = cmd or (QUICK.get(name, SCENES[name]) if args.quick else SCENES[name])
    repo = Path(__file__).resolve().parents[2]
    args.work.mkdir(parents=True, exist_ok=True)
    trees = {label: worktree(repo, c, args.work) for label, c in (("A", args.a), ("B", args.b))}
    rows = []
    report = []
    for scene, cmd in scenes.items():
        short = {}  # CPU seconds and steps of a 2-step run: the start-up to subtract
        for label, (sha, tree) in trees.items():  # compile the forms, untimed
            s, _ = run(args.python, tree, cmd, args.work / "runs" / scene / f"{label}-warmup")
            t_short = s.get("restart", {}).get("t", 0.0) + SHORT_T_END
            s, cpu = run(args.python, tree, f"{cmd} --t-end {t_short!r}",
                         args.work / "runs" / scene / f"{label}-short")
            short[label] = (cpu, steps_run(s))
        times = {"A": [], "B": []}
        cpus = {"A": [], "B": []}
        last = {}
        for r in range(args.repeat):
            order = ("A", "B") if r % 2 == 0 else ("B", "A")
            outs = {label: args.work / "runs" / scene / f"{label}-{r}" for label in order}
            if args.side_by_side:   # both start now, one per core
                jobs = {k: start(args.python, trees[k][1], cmd, outs[k]) for k in order}
                done = {k: finish(jobs[k]) for k in order}
            else:
                done = {k: run(args.python, trees[k][1], cmd, outs[k]) for k in order}
            for label in order:
                sha, tree = trees[label]
                out = outs[label]
                s, cpu = done[label]
                ms = 1e3 * s["wall_time_s"] / steps_run(s)
                cost = s.get("step_cost", {})
                times[label].append(ms)
                cpu_ms = 1e3 * (cpu - short[label][0]) / (steps_run(s) - short[label][1])
                cpus[label].append(cpu_ms)
                last[label] = out
                rows.append({"scene": scene, "commit": label, "sha": sha[:10], "repeat": r,
                             "status": s["status"], "steps": steps_run(s),
                             "wall_time_s": s["wall_time_s"], "ms_per_step": ms,
                             "process_cpu_s": cpu, "cpu_ms_per_step": cpu_ms,
                             "newton_its_per_step": its_per_step(s),
                             "jacobians_per_step": s["timings_rank0"].get(
                                 "factorization", {}).get("count", 0) / steps_run(s),
                             "floor_ms": 1e3 * cost["floor_s"] if "floor_s" in cost else None,
                             "floor_ratio": cost.get("floor_ratio"),
                             **part_ms(s), "stored": s.get("stored"),
                             "nonzero": s.get("nonzero"),
                             "matrix_builds": s.get("matrix_builds"), "command": cmd})
                print(f"{scene} {label} run {r}: {ms:.1f} ms/step", flush=True)
        diff, rel, col = probe_difference(last["A"] / "probes.csv", last["B"] / "probes.csv")
        med = {k: statistics.median(v) for k, v in times.items()}
        cpu_med = {k: statistics.median(v) for k, v in cpus.items()}
        per = {k: [x for x in rows if x["scene"] == scene and x["commit"] == k] for k in "AB"}
        report.append((scene, med["A"], med["B"], med["A"] / med["B"], cpu_med["A"],
                       cpu_med["B"], cpu_med["A"] / cpu_med["B"],
                       statistics.median(x["newton_its_per_step"] for x in per["A"]),
                       statistics.median(x["newton_its_per_step"] for x in per["B"]),
                       statistics.median(x["jacobians_per_step"] for x in per["B"]),
                       diff, rel, col))
    with open(args.work / "bench_commits.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"\nA = {args.a} ({trees['A'][0][:10]}), B = {args.b} ({trees['B'][0][:10]}), "
          f"{args.repeat} A/B pairs, median\n")
    print("| scene | A ms/step | B ms/step | A/B | A CPU ms/step | B CPU ms/step | A/B CPU "
          "| A its/step | B its/step | B Jacobians/step | max probe diff | rel. | column |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for scene, a, b, ratio, ca, cb, cratio, ia, ib, jb, diff, rel, col in report:
        print(f"| {scene} | {a:.1f} | {b:.1f} | {ratio:.2f} | {ca:.1f} | {cb:.1f} | {cratio:.2f} "
              f"| {ia:.2f} | {ib:.2f} | {jb:.2f} | {diff:.2e} | {rel:.1e} | {col} |")
    print("\nfastest run per commit, ms per step (one LU: ms per factorization); the "
          "Jacobian's entries at the end (contact scene)\n")
    head = ["scene", "commit", "step", "contact", "LU", "one LU", "Jacobian asm",
            "residual asm", "shadow", "stored", "non-zero", "matrix builds"]
    print("| " + " | ".join(head) + " |\n|" + "---|" * len(head))
    for scene in scenes:
        for label in "AB":
            best = min((x for x in rows if x["scene"] == scene and x["commit"] == label),
                       key=lambda x: x["ms_per_step"])
            print(f"| {scene} | {label} | {best['ms_per_step']:.1f} | "
                  + " | ".join(f"{best[f'{k}_ms']:.2f}" for k in (*PARTS[:2], "lu_each",
                                                                  *PARTS[2:]))
                  + " | " + " | ".join("" if best[k] is None else f"{best[k]:.4g}"
                                       for k in ("stored", "nonzero", "matrix_builds")) + " |")
    print(f"\nrows: {args.work / 'bench_commits.csv'}")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:  # on another commit's library: no cli.main there
        worker(sys.argv[2:])
    else:
        cli.main(main)
