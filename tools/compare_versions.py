"""Run the verification cases and the paper's quick examples on Debian 12 (this machine)
and in the Debian 13 root (tools/debian13.sh), and compare their probe histories.

    .venv/bin/python tools/compare_versions.py [--tol 1e-8]

Exit status 1 if any history differs by more than ``tol`` relative to its column's scale.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUNS = {
    "vibration": ["scripts/checks/verification.py", "cantilever-vibration", "--quick",
                  "--no-progress"],
    "cantilever_thermal": ["scripts/cantilever_thermal.py", "--quick", "--no-progress"],
    "satellite": ["scripts/satellite_array.py", "--quick", "--no-progress"],
    "maneuver": ["scripts/maneuver.py", "--quick", "--no-progress", "--model", "rfc"],
}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tol", type=float, default=1e-8)
    args = p.parse_args()
    out = ROOT / ".cache" / "compare_versions"
    worst = {}
    for name, cmd in RUNS.items():
        d12, d13 = out / name / "debian12", out / name / "debian13"
        subprocess.run([sys.executable, *cmd, "--out", str(d12)], cwd=ROOT, check=True,
                       capture_output=True)
        subprocess.run(["bash", "tools/debian13.sh", "/opt/rftc-venv/bin/python", *cmd,
                        "--out", f"/src/{d13.relative_to(ROOT)}"], cwd=ROOT, check=True,
                       capture_output=True)
        a, b = (np.genfromtxt(d / "probes.csv", delimiter=",", names=True, deletechars="")
                for d in (d12, d13))
        if len(a) != len(b):
            print(f"{name}: {len(a)} rows on Debian 12, {len(b)} on Debian 13")
            worst[name] = np.inf
            continue
        errs = {}
        for col in a.dtype.names:
            if col.endswith("residual"):
                continue
            scale = max(np.abs(a[col]).max(), 1e-300)
            if col.split(".")[-1] in ("u", "v", "w"):
                scale = max(scale, 1.0)  # differences of positions of order 1-10 m
            errs[col] = float(np.abs(a[col] - b[col]).max() / scale)
        worst[name] = max(errs.values())
        print(f"{name}: max relative difference {worst[name]:.2e} "
              f"({max(errs, key=errs.get)})")
    bad = [n for n, e in worst.items() if not e <= args.tol]
    if bad:
        print(f"differ by more than {args.tol:g}: {', '.join(bad)}")
        return 1
    print(f"all probe histories agree to {args.tol:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
