"""Outputs of a run (DESIGN.md section 5): probes CSV, summary JSON, XDMF fields, plots.

Every writer flushes as it goes, so a run that stops early still leaves readable files.
"""
from __future__ import annotations

import csv
import json
import logging
import os
from pathlib import Path
from typing import Sequence

import numpy as np
import ufl
from dolfinx import fem, io as dio
from mpi4py import MPI

from . import compat

log = logging.getLogger(__name__)


class ProbeCSV:
    """``probes.csv``: a ``t`` column and one column per probe quantity (rank 0 writes)."""

    def __init__(self, path: Path, names: Sequence[str], comm: MPI.Comm = MPI.COMM_WORLD) -> None:
        self.comm = comm
        self.path = Path(path)
        self.names = ["t", *names]
        self.rows: list[list[float]] = []
        if comm.rank == 0:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "w", newline="")
            self._writer = csv.writer(self._fh)
            self._writer.writerow(self.names)
            self._fh.flush()

    def write(self, t: float, values: np.ndarray | None) -> None:
        """Append a row (values given on rank 0)."""
        if self.comm.rank == 0:
            row = [float(t), *[float(v) for v in values]]
            self.rows.append(row)
            self._writer.writerow([repr(v) for v in row])
            self._fh.flush()

    def column(self, name: str) -> np.ndarray:
        """History of one column (rank 0)."""
        k = self.names.index(name)
        return np.array([r[k] for r in self.rows])

    def close(self) -> None:
        if self.comm.rank == 0 and not self._fh.closed:
            self._fh.close()


def write_summary(path: Path, summary: dict, comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """``summary.json`` (rank 0): strict JSON, NaN and +-inf written as null, replaced
    atomically (a temporary file renamed over it), so a reader never sees half a file."""
    if comm.rank != 0:
        return
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)


def json_safe(value):
    """``value`` with numpy scalars/arrays as Python numbers/lists, Paths as strings and
    every non-finite float as None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_safe(v) for v in (value.tolist() if isinstance(value, np.ndarray)
                                       else value)]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, (bool, int, str)):
        return value
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


class PlateFields:
    """Time series of one plate's fields on Q1 Lagrange spaces in an XDMF file.

    Displacement r - X (3-vector, for ParaView's Warp By Vector) and von Mises stress at the
    top and bottom faces; extra scalar fields (T0, T1 ...) by UFL expression, or as a
    ready DG0 Function (e.g. the contact pressure) written as it is.
    """

    def __init__(self, xdmf: dio.XDMFFile, plate, scalars: dict[str, object] | None = None) -> None:
        msh = plate.mesh
        X = ufl.SpatialCoordinate(msh)
        V1 = compat.function_space(msh, compat.lagrange_element(msh, 1, (3,)))
        S1 = compat.function_space(msh, compat.lagrange_element(msh, 1))
        pts = V1.element.interpolation_points
        pts = pts() if callable(pts) else pts
        h = plate.material.thickness
        exprs = {"displacement": (plate.r - ufl.as_vector([X[0], X[1], 0.0]), V1)}
        exprs["von_mises_top"] = (plate.von_mises(0.5 * h), S1)
        exprs["von_mises_bottom"] = (plate.von_mises(-0.5 * h), S1)
        self._items = []
        for name, e in (scalars or {}).items():
            if isinstance(e, fem.Function):
                self._items.append((e, None))
            else:
                exprs[name] = (e, S1)
        for name, (e, V) in exprs.items():
            f = fem.Function(V, name=f"{plate.name}_{name}")
            self._items.append((f, compat.expression(e, pts)))
        self.xdmf = xdmf
        xdmf.write_mesh(msh)

    def write(self, t: float) -> None:
        for f, e in self._items:
            if e is not None:
                f.interpolate(e)
            compat.xdmf_write_function(self.xdmf, f, t)


def plot_probes(csv_path: Path, out_png: Path, columns: Sequence[str], title: str = "",
                ylabels: Sequence[str] | None = None, stopped_at: float | None = None) -> None:
    """One subplot per probe column against t (rank-0 helper); ``stopped_at``: the time a
    run that did not reach its end stopped, said in the title."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = np.atleast_1d(np.genfromtxt(csv_path, delimiter=",", names=True, deletechars=""))
    n = len(columns)
    fig, axes = plt.subplots(n, 1, figsize=(7, 2.4 * n), sharex=True, squeeze=False)
    for ax, col, lab in zip(axes[:, 0], columns, ylabels or columns):
        ax.plot(data["t"], data[col], lw=1.2)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    if stopped_at is not None:
        title = f"{title} (stopped at t = {stopped_at:.6g} s)".lstrip()
        axes[0, 0].set_title(title, color="red")
    elif title:
        axes[0, 0].set_title(title)
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)
