# # Two commits side by side: ms per step of the same scenes, and how far their probes differ
#
# Builds a `git worktree` of each commit (under --work, reused on a rerun), runs every scene
# once in each to compile its forms (not timed), then --repeat A/B pairs, alternating which
# commit goes first, so that the machine's load falls on both alike. Per scene it prints the
# median ms per step (summary.json: wall_time_s / steps) of each commit, their ratio A/B,
# the CPU ms per step (the process's user + system time less that of a 2-step run of the
# same scene, per step: a loaded machine's time slicing does not enter it) and its ratio,
# the Newton
# iterations and Jacobians per step, and the largest difference of the probe
# histories of the last pair (absolute, and relative to the column's largest |value|).
# Every run is a row of `bench_commits.csv` in --work.
#
# ```
# python scripts/bench_commits.py c171333 HEAD --scene satellite --scene deploy_nocontact
# python scripts/bench_commits.py c171333 HEAD --scene satellite --repeat 5 --work /tmp/ab
# python scripts/bench_commits.py A B --scene "mine=scripts/spin_up.py --quick"
# ```
#
# A scene is a name from SCENES or "name=script args..." (run from the worktree's root with
# --out and --no-progress added). The worktrees' forms compile into the usual FFCx cache.
from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import shlex
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

from rftc_fem import cli

SHORT_T_END = 0.1  # two steps at the scenes' dt
SCENES = {
    "satellite": "scripts/satellite_array.py --t-end 5 --nx 16 --pictures",
    "deploy_nocontact": "scripts/deploy_array.py --t-end 5 --thermal off --contact off "
                        "--pictures",
    "deploy": "scripts/deploy_array.py --t-end 2 --pictures",
}


def worktree(repo: Path, commit: str, work: Path) -> tuple[str, Path]:
    """(full sha, path) of a detached worktree of ``commit`` under ``work``."""
    sha = subprocess.run(["git", "-C", str(repo), "rev-parse", commit], check=True,
                         capture_output=True, text=True).stdout.strip()
    path = work / f"wt-{sha[:10]}"
    if not (path / ".git").exists():
        subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", str(path), sha],
                       check=True, capture_output=True)
    return sha, path


def run(python: str, tree: Path, command: str, out: Path) -> tuple[dict, float]:
    """Run one scene in a worktree: its summary.json and the CPU seconds (user + system)
    of the whole process (start-up included)."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    argv = [python, *shlex.split(command), "--no-progress", "--out", str(out)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = subprocess.run(argv, cwd=tree, env=env, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed in {tree}:\n{proc.stderr[-3000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return json.loads((out / "summary.json").read_text()), cpu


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


def main() -> None:
    p = cli.Parser(description="Two commits side by side: ms/step and probe differences of "
                               "the same scenes",
                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("a", help="commit A (e.g. the baseline)")
    p.add_argument("b", help="commit B")
    p.add_argument("--scene", action="append", default=None,
                   help=f"scene name ({', '.join(SCENES)}) or name=command; repeatable")
    p.add_argument("--repeat", type=int, default=3, help="A/B pairs per scene")
    p.add_argument("--work", type=Path, default=Path("/tmp/bench_commits"),
                   help="worktrees, runs and the CSV")
    p.add_argument("--python", default=sys.executable, help="interpreter for the scenes")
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
        scenes[name] = cmd or SCENES[name]
    repo = Path(__file__).resolve().parents[1]
    args.work.mkdir(parents=True, exist_ok=True)
    trees = {label: worktree(repo, c, args.work) for label, c in (("A", args.a), ("B", args.b))}
    rows = []
    report = []
    for scene, cmd in scenes.items():
        short = {}  # CPU seconds and steps of a 2-step run: the start-up to subtract
        for label, (sha, tree) in trees.items():  # compile the forms, untimed
            run(args.python, tree, cmd, args.work / "runs" / scene / f"{label}-warmup")
            s, cpu = run(args.python, tree, f"{cmd} --t-end {SHORT_T_END}",
                         args.work / "runs" / scene / f"{label}-short")
            short[label] = (cpu, s["steps"])
        times = {"A": [], "B": []}
        cpus = {"A": [], "B": []}
        last = {}
        for r in range(args.repeat):
            for label in (("A", "B") if r % 2 == 0 else ("B", "A")):
                sha, tree = trees[label]
                out = args.work / "runs" / scene / f"{label}-{r}"
                s, cpu = run(args.python, tree, cmd, out)
                ms = 1e3 * s["wall_time_s"] / s["steps"]
                cost = s.get("step_cost", {})
                times[label].append(ms)
                cpu_ms = 1e3 * (cpu - short[label][0]) / (s["steps"] - short[label][1])
                cpus[label].append(cpu_ms)
                last[label] = out
                rows.append({"scene": scene, "commit": label, "sha": sha[:10], "repeat": r,
                             "status": s["status"], "steps": s["steps"],
                             "wall_time_s": s["wall_time_s"], "ms_per_step": ms,
                             "process_cpu_s": cpu, "cpu_ms_per_step": cpu_ms,
                             "newton_its_per_step": s["newton_iterations"] / s["steps"],
                             "jacobians_per_step": s["timings_rank0"].get(
                                 "factorization", {}).get("count", 0) / s["steps"],
                             "floor_ms": 1e3 * cost["floor_s"] if "floor_s" in cost else None,
                             "floor_ratio": cost.get("floor_ratio"),
                             "command": cmd})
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
    print(f"\nrows: {args.work / 'bench_commits.csv'}")


if __name__ == "__main__":
    cli.main(main)
