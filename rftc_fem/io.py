"""Outputs of a run (README, "What a run writes"): probes CSV, summary JSON, XDMF fields, plots.

Every writer flushes as it goes, so a run that stops early still leaves readable files.
"""
from __future__ import annotations

import csv
import json
import logging
import os
from pathlib import Path
from typing import Mapping, Sequence

import h5py
import numpy as np
import ufl
from dolfinx import fem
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


def read_probes(path: Path) -> dict[str, np.ndarray]:
    """A ``probes.csv`` as {column ("t" or a probe name): values}."""
    d = np.genfromtxt(path, delimiter=",", names=True, deletechars="", ndmin=1)
    return {name: np.atleast_1d(d[name]) for name in d.dtype.names}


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


def _owned_node_coordinates(V: fem.FunctionSpace) -> np.ndarray:
    """Material coordinates (n_owned, 2) of a Q1 space's owned nodes, exact: node k of a
    cell is geometry node k of that cell (the same Q1 layout), so no push-forward round-off
    makes them differ between partitions."""
    msh = V.mesh
    cells = compat.cell_dofs_array(V)
    im = V.dofmap.index_map
    X = np.zeros((im.size_local + im.num_ghosts, 2))
    X[cells.ravel()] = msh.geometry.x[compat.geometry_dofmap(msh)[:len(cells)].ravel(), :2]
    return X[:im.size_local]


class PlateFields:
    """One plate's fields at its Q1 nodes (and DG0 cells), gathered on rank 0.

    Nodal: ``displacement`` r - R from the reference configuration R (the plate's initial
    map into the global frame: the stowed array of the deployment, the placed panel of the
    satellite), so a plate at rest shows zero; von Mises stress at the top and bottom faces
    (Eqs. 7-8, 10); extra scalars (T0, T1, c_s ...) by UFL expression. Per cell: a ready
    DG0 Function (e.g. the contact pressure) as it is. On rank 0, ``reference`` is R at the
    nodes (so reference + displacement = r there), ``material`` their material coordinates
    and ``quads`` the cells (counter-clockwise, XDMF order). Nodes and cells are sorted by
    material coordinates, so what rank 0 gets does not depend on the partition.
    """

    def __init__(self, plate, scalars: dict[str, ufl.core.expr.Expr] | None = None) -> None:
        msh = plate.mesh
        self.comm = msh.comm
        self.name = plate.name
        V1 = compat.function_space(msh, compat.lagrange_element(msh, 1, (3,)))
        S1 = compat.function_space(msh, compat.lagrange_element(msh, 1))
        pts = compat.interpolation_points(V1)
        h = plate.material.thickness
        nodal = {"displacement": plate.r - plate.R,
                 "von_mises_top": plate.von_mises(0.5 * h),
                 "von_mises_bottom": plate.von_mises(-0.5 * h)}
        self._cell_functions: dict[str, fem.Function] = {}
        for name, e in (scalars or {}).items():
            if isinstance(e, fem.Function) and e.function_space.dofmap.dof_layout.num_dofs == 1:
                self._cell_functions[name] = e
            else:
                nodal[name] = e
        self._nodal = {name: (fem.Function(V1 if e.ufl_shape else S1), compat.expression(e, pts))
                       for name, e in nodal.items()}
        self._nc = msh.topology.index_map(msh.topology.dim).size_local
        self._order: dict[int, np.ndarray] = {}  # rank 0: block size -> sorting of the nodes
        self.material = self.quads = None
        for V in (V1, S1):
            X = self.comm.gather(_owned_node_coordinates(V), root=0)
            if self.comm.rank == 0:
                X = np.concatenate(X)  # rank order = global index order
                self._order[V.dofmap.index_map_bs] = np.lexsort((X[:, 0], X[:, 1]))
                self.material = X[self._order[1]] if V is S1 else None
        quads = S1.dofmap.index_map.local_to_global(compat.cell_dofs_array(S1)[:self._nc].ravel())
        quads = self.comm.gather(quads.reshape(-1, 4), root=0)
        R = fem.Function(V1)
        R.interpolate(compat.expression(plate.R, pts))
        self.reference = self._gather_nodes(R)
        if self.comm.rank == 0:
            order = self._order[1]
            position = np.empty(len(order), dtype=np.int64)
            position[order] = np.arange(len(order))
            quads = position[np.concatenate(quads)][:, [0, 1, 3, 2]]  # DOLFINx -> XDMF order
            centre = self.material[quads].mean(axis=1)
            self._cell_order = np.lexsort((centre[:, 0], centre[:, 1]))
            self.quads = quads[self._cell_order]

    @property
    def node_fields(self) -> list[str]:
        return list(self._nodal)

    @property
    def cell_fields(self) -> list[str]:
        return list(self._cell_functions)

    def _gather_nodes(self, f: fem.Function) -> np.ndarray | None:
        """Values (n, 3) or (n,) of a Q1 Function at the sorted nodes on rank 0, else None."""
        V = f.function_space
        bs = V.dofmap.index_map_bs
        parts = self.comm.gather(f.x.array.reshape(-1, bs)[:V.dofmap.index_map.size_local],
                                 root=0)
        if self.comm.rank != 0:
            return None
        v = np.concatenate(parts)[self._order[bs]]
        return v if bs > 1 else v[:, 0]

    def _gather_cells(self, f: fem.Function) -> np.ndarray | None:
        """Values (m,) of a DG0 Function on the sorted cells on rank 0, else None."""
        own = f.x.array[compat.cell_dofs_array(f.function_space)[:self._nc, 0]]
        parts = self.comm.gather(own, root=0)
        return None if self.comm.rank != 0 else np.concatenate(parts)[self._cell_order]

    def values(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]] | None:
        """(nodal, cellwise) fields of the current state on rank 0, None elsewhere
        (collective)."""
        nodal = {}
        for name, (f, e) in self._nodal.items():
            f.interpolate(e)
            nodal[name] = self._gather_nodes(f)
        cells = {name: self._gather_cells(f) for name, f in self._cell_functions.items()}
        return (nodal, cells) if self.comm.rank == 0 else None


class FieldsXDMF:
    """``fields.xdmf`` (XDMF 3) with its HDF5 data in the directory ``fields/`` beside it.

    All plates of a scene form one unstructured quadrilateral mesh whose geometry is their
    reference configuration in the global frame (``fields/mesh.h5``); every output time is
    one Grid of a temporal collection holding every array (``fields/NNNNNN.h5``):
    ``displacement`` (node vector, so mesh + displacement = current position: ParaView's
    Warp By Vector), von Mises stress, the scene's scalars, DG0 fields as cell data, and
    the cell array ``plate`` (k for the k-th plate, named in the XDMF's ``plates``
    Information). A field a plate does not have is NaN on it. Rank 0 writes; each time's
    HDF5 file is complete and renamed into place before fields.xdmf is replaced (written to
    a temporary file, then renamed), so a run stopped at any moment, even by SIGKILL, leaves
    a valid fields.xdmf with every time written so far.
    """

    def __init__(self, path: Path, plates: Sequence, scalars: dict | None = None,
                 comm: MPI.Comm = MPI.COMM_WORLD) -> None:
        self.comm = comm
        self.path = Path(path)
        self.data_dir = self.path.with_suffix("")
        self.plates = [PlateFields(p, (scalars or {}).get(p.name)) for p in plates]
        self._grids: list[str] = []
        if comm.rank != 0:
            return
        self.node_fields = list(dict.fromkeys(n for p in self.plates for n in p.node_fields))
        self.cell_fields = list(dict.fromkeys(n for p in self.plates for n in p.cell_fields))
        offsets = np.cumsum([0] + [len(p.reference) for p in self.plates])
        self._nodes = offsets
        self._cells = np.cumsum([0] + [len(p.quads) for p in self.plates])
        self.data_dir.mkdir(parents=True, exist_ok=True)
        mesh = {"geometry": np.concatenate([p.reference for p in self.plates]),
                "topology": np.concatenate([p.quads + o for p, o in zip(self.plates, offsets)]),
                "plate": np.concatenate([np.full(len(p.quads), k + 1, dtype=np.int32)
                                         for k, p in enumerate(self.plates)])}
        self._write_h5("mesh.h5", mesh)
        self._mesh_items = {k: self._item("mesh.h5", k, a) for k, a in mesh.items()}

    def _write_h5(self, name: str, arrays: dict[str, np.ndarray]) -> None:
        """fields/<name>: complete under a temporary name, then renamed into place."""
        tmp = self.data_dir / f".{name}.tmp"
        with h5py.File(tmp, "w") as f:
            for key, a in arrays.items():
                f.create_dataset(key, data=a)
        os.replace(tmp, self.data_dir / name)

    def _item(self, file: str, key: str, a: np.ndarray) -> str:
        kind = "Int" if np.issubdtype(a.dtype, np.integer) else "Float"
        dims = " ".join(str(d) for d in a.shape)
        return (f'<DataItem Dimensions="{dims}" NumberType="{kind}" Precision="{a.itemsize}" '
                f'Format="HDF">{self.data_dir.name}/{file}:/{key}</DataItem>')

    def write(self, t: float) -> None:
        """Append the fields of the current state at time t (collective)."""
        values = [p.values() for p in self.plates]
        if self.comm.rank != 0:
            return
        n, m = self._nodes[-1], self._cells[-1]
        arrays = {}
        for name in self.node_fields:
            shape = next(v[0][name].shape[1:] for v in values if name in v[0])
            a = np.full((n, *shape), np.nan)
            for k, (nodal, _) in enumerate(values):
                if name in nodal:
                    a[self._nodes[k]:self._nodes[k + 1]] = nodal[name]
            arrays[name] = a
        cell_arrays = {}
        for name in self.cell_fields:
            a = np.full(m, np.nan)
            for k, (_, cells) in enumerate(values):
                if name in cells:
                    a[self._cells[k]:self._cells[k + 1]] = cells[name]
            cell_arrays[name] = a
        step = f"{len(self._grids):06d}.h5"
        self._write_h5(step, {**arrays, **cell_arrays})
        mesh = self._mesh_items
        attrs = [f'<Attribute Name="plate" AttributeType="Scalar" Center="Cell">'
                 f'{mesh["plate"]}</Attribute>']
        for name, a in arrays.items():
            kind = "Vector" if a.ndim == 2 else "Scalar"
            attrs.append(f'<Attribute Name="{name}" AttributeType="{kind}" Center="Node">'
                         f'{self._item(step, name, a)}</Attribute>')
        for name, a in cell_arrays.items():
            attrs.append(f'<Attribute Name="{name}" AttributeType="Scalar" Center="Cell">'
                         f'{self._item(step, name, a)}</Attribute>')
        body = "\n        ".join(attrs)
        self._grids.append(
            f'      <Grid Name="t{len(self._grids)}" GridType="Uniform">\n'
            f'        <Time Value="{float(t)!r}"/>\n'
            f'        <Topology TopologyType="Quadrilateral" NumberOfElements="{m}" '
            f'NodesPerElement="4">{mesh["topology"]}</Topology>\n'
            f'        <Geometry GeometryType="XYZ">{mesh["geometry"]}'
            f'</Geometry>\n        {body}\n      </Grid>\n')
        names = " ".join(p.name for p in self.plates)
        text = ('<?xml version="1.0"?>\n<Xdmf Version="3.0">\n  <Domain>\n'
                f'    <Information Name="plates" Value="{names}"/>\n'
                '    <Grid Name="fields" GridType="Collection" CollectionType="Temporal">\n'
                + "".join(self._grids) + "    </Grid>\n  </Domain>\n</Xdmf>\n")
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        tmp.write_text(text)
        os.replace(tmp, self.path)


def plot_probes(history: Mapping[str, np.ndarray], out_png: Path, columns: Sequence[str],
                title: str = "", ylabels: Sequence[str] | None = None,
                stopped_at: float | None = None) -> None:
    """One subplot per probe column of ``history`` ({"t" or probe name: values}, as
    :func:`read_probes` or a run returns it) against t (rank-0 helper); ``stopped_at``: the
    time a run that did not reach its end stopped, said in the title."""
    # imported here, not with the module: every run imports this module, only a plot needs
    # pyplot (0.3 s), and its off-screen backend is chosen only when a figure is drawn
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(columns)
    fig, axes = plt.subplots(n, 1, figsize=(7, 2.4 * n), sharex=True, squeeze=False)
    for ax, col, lab in zip(axes[:, 0], columns, ylabels or columns):
        ax.plot(history["t"], history[col], lw=1.2)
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
