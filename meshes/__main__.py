"""Write a scene's geometry with meshio, to look at before a run (ParaView: colour by
``part``).

    python -m meshes satellite satellite.vtu --nx 16 --ny 2
    python -m meshes deployment stowed.vtu --theta0 2
    python -m meshes deployment deployed.vtu --deployed
    python -m meshes check my_panel.msh
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from . import FoldedArray, PanelMeshError, deployment, read, satellite, write


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m meshes", description=__doc__.splitlines()[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    sub = p.add_subparsers(dest="what", required=True)
    s = sub.add_parser("satellite", help="Sec. 7.1 hub and array (Fig. 12)")
    s.add_argument("file")
    s.add_argument("--length", type=float, default=8.0, help="array length L^P (m)")
    s.add_argument("--width", type=float, default=1.0, help="array width W^P (m)")
    s.add_argument("--nx", type=int, default=16)
    s.add_argument("--ny", type=int, default=2)
    d = sub.add_parser("deployment", help="Sec. 7.2 folded array and satellite (Fig. 20)")
    d.add_argument("file")
    d.add_argument("--length", type=float, default=5.0, help="deployed length L^P (m)")
    d.add_argument("--width", type=float, default=1.0, help="panel width W^P (m)")
    d.add_argument("--theta0", type=float, default=2.0, help="stowed angle between panels (deg)")
    d.add_argument("--nx", type=int, default=4)
    d.add_argument("--ny", type=int, default=2)
    d.add_argument("--deployed", action="store_true", help="the deployed configuration")
    c = sub.add_parser("check", help="check a panel mesh for the plate element")
    c.add_argument("file")
    a = p.parse_args(argv)
    try:
        if a.what == "check":
            m = read(a.file)
            lo, hi = m.bounds
            print(f"{a.file}: {len(m.cells)} cells of {m.cell_size[0]:g} x {m.cell_size[1]:g} m "
                  f"in [{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, {hi[1]:g}] m: usable")
            return 0
        if a.what == "satellite":
            parts = satellite(a.length, a.width, a.nx, a.ny)
        else:
            geo = FoldedArray(length=a.length, width=a.width, theta0=np.deg2rad(a.theta0))
            parts = deployment(geo, a.nx, a.ny, stowed=not a.deployed)
        write(a.file, parts)
    except (PanelMeshError, ValueError) as err:
        print(f"python -m meshes: {err}", file=sys.stderr)
        return 2
    print(f"{a.file}: {', '.join(p.name for p in parts)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
