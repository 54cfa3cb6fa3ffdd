"""Compare the probe histories of two sets of runs, run by run and column by column.

    python scripts/checks/compare_runs.py A B [--tol 0] [--csv FILE]

A and B are two output directories of ``scripts/paper.py`` (their ``runs/<name>/``), or two
single run directories (each with a ``probes.csv``). A refactor that must not change results
is checked by ``make paper-quick`` at both commits (``--out`` apart) and ``--tol 0``: every
history equal bit for bit. For each run present in both it prints the largest difference of
any column relative to that column's scale (max |a|, or 1 where the column is zero), the
column where it occurs, and whether the times and row counts agree. Exit status 1 if a run
differs by more than ``tol`` or is missing from one side.
"""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from rftc_fem import cli  # noqa: E402
from rftc_fem.io import read_probes  # noqa: E402


def runs(base: Path, name: str | None = None) -> dict[str, Path]:
    """{run name: its probes.csv} of a paper output directory or of one run directory
    (named ``name``, default its directory's)."""
    if (base / "probes.csv").is_file():
        return {name or base.name: base / "probes.csv"}
    return {p.parent.name: p for p in sorted((base / "runs").glob("*/probes.csv"))}


def compare(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> tuple[float, str, str]:
    """(largest relative difference, its column, remark) of two probe histories."""
    if list(a) != list(b):
        return np.inf, "", f"columns differ: {sorted(set(a) ^ set(b))}"
    if len(a["t"]) != len(b["t"]):
        return np.inf, "", f"{len(a['t'])} vs {len(b['t'])} rows"
    worst, where = 0.0, ""
    for name in a:
        x, y = a[name], b[name]
        both_nan = np.isnan(x) & np.isnan(y)
        if np.any(np.isnan(x) != np.isnan(y)):
            return np.inf, name, "NaN on one side only"
        scale = float(np.max(np.abs(x[~both_nan]), initial=0.0)) or 1.0
        d = float(np.max(np.abs(x[~both_nan] - y[~both_nan]), initial=0.0)) / scale
        if d > worst or not where:
            worst, where = d, name
    return worst, where, ""


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(description=__doc__.splitlines()[0])
    p.add_argument("a", type=Path, help="first output directory")
    p.add_argument("b", type=Path, help="second output directory")
    p.add_argument("--tol", type=cli.nonnegative, default=0.0,
                   help="largest accepted relative difference (0: bit for bit)")
    p.add_argument("--csv", type=Path, default=None, help="also write the table here")
    args, rest = p.parse_known_args(argv)
    if rest:
        p.error(f"unrecognized argument {rest[0]!r}")
    # two single run directories are compared with each other, whatever their names
    pair = args.a.name if args.a.name == args.b.name else f"{args.a.name} vs {args.b.name}"
    single = all((d / "probes.csv").is_file() for d in (args.a, args.b))
    ra, rb = runs(args.a, pair if single else None), runs(args.b, pair if single else None)
    if not ra or not rb:
        print(f"no probes.csv under {args.a if not ra else args.b}", file=sys.stderr)
        return 2
    rows, bad = [], 0
    for name in sorted(set(ra) | set(rb)):
        if name not in ra or name not in rb:
            rows.append((name, "inf", "", f"only in {args.a if name in ra else args.b}"))
            bad += 1
            continue
        d, col, remark = compare(read_probes(ra[name]), read_probes(rb[name]))
        bad += d > args.tol
        rows.append((name, f"{d:.3g}", col, remark or ("equal" if d == 0 else "")))
    width = max(len(r[0]) for r in rows)
    print(f"{'run':<{width}}  max rel. diff  column  remark")
    for r in rows:
        print(f"{r[0]:<{width}}  {r[1]:>13}  {r[2]}  {r[3]}")
    print(f"{len(rows) - bad}/{len(rows)} runs within {args.tol:g}")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["run", "max_rel_diff", "column", "remark"])
            w.writerows(rows)
    return 1 if bad else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except cli.UsageError as err:  # one line, exit 2, as every script (README)
        print(f"{Path(sys.argv[0]).name}: error: {err}", file=sys.stderr)
        sys.exit(cli.EXIT_USAGE)
