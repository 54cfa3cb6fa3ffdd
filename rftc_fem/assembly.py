"""Monolithic residual and Jacobian of coupled fields (Eq. 69-73) as PETSc objects.

Every unknown field (plate positions, temperatures ...) is a DOLFINx Function with its own
residual form; the Jacobian blocks are ``ufl.derivative`` of each residual with respect to
each field, so the coupled Newton matrix is exact. DOLFINx assembles the field blocks into
one matrix in its block layout.
"""
from __future__ import annotations

import logging
from typing import Callable, Protocol, Sequence

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from . import compat, profiling

log = logging.getLogger(__name__)


def _nonzero(form: ufl.Form) -> bool:
    """True if a UFL form has integrals after expanding derivatives."""
    expanded = ufl.algorithms.expand_derivatives(form)
    return not expanded.empty()


class GlobalTerm(Protocol):
    """Global ("real-space") unknowns and their couplings (rigid bodies, multipliers).

    ``size`` unknowns, replicated on every rank; ``bind`` gives the term its first global
    index and the field index maps. ``contribute`` returns, for the entries this rank
    computes, residual rows (global index, value) and Jacobian blocks (rows, cols, dense);
    a block with (n, 1) rows and columns and (n, 1, 1) values is a batch of n entries.
    ``pattern`` lists the (rows, cols) blocks it may fill (a term whose blocks change, e.g.
    contact, calls ``system.request_pattern_update()``); ``prescribed`` the global rows
    held fixed (value already set by ``set_time``).
    """

    size: int

    def bind(self, system: "MonolithicSystem", offset: int) -> None: ...
    def values(self) -> np.ndarray: ...
    def set_values(self, v: np.ndarray) -> None: ...
    def pattern(self) -> list[tuple[np.ndarray, np.ndarray]]: ...
    def contribute(self, jacobian: bool) -> tuple[list, list]: ...
    def prescribed(self) -> np.ndarray: ...


class MonolithicSystem:
    """Residual F(x) and Jacobian J(x) of fields ``unknowns`` with residual forms ``residuals``.

    ``bcs`` are Dirichlet conditions on any of the fields: the state is kept satisfying them
    (``apply_bcs``), so Newton corrections vanish there. ``form_options`` go to FFCx.
    ``global_terms`` append global unknowns (rigid-body coordinates, Lagrange multipliers) to
    the field unknowns: they are numbered after all field DOFs and owned by the last rank,
    so the field DOFs keep DOLFINx's block numbering; the matrix is the field pattern
    bordered by the terms' couplings (Eqs. 69-73). Without global terms the DOLFINx block
    matrix is used as it is.
    """

    matrix_listeners: list[Callable[[PETSc.Mat], None]]
    """Called with the new matrix whenever the bordered matrix is rebuilt (a solver holding
    ``A`` rebinds it)."""

    def __init__(self, unknowns: Sequence[fem.Function], residuals: Sequence[ufl.Form],
                 bcs: Sequence[fem.DirichletBC] | None = None,
                 form_options: dict | None = None,
                 global_terms: Sequence[GlobalTerm] | None = None) -> None:
        if len(unknowns) != len(residuals):
            raise ValueError(f"{len(unknowns)} unknowns but {len(residuals)} residuals")
        self.unknowns = list(unknowns)
        self.bcs = list(bcs or [])
        opts = dict(form_options or {})
        with profiling.timed("compile_forms"):
            self.F = [compat.form(Fi, opts) for Fi in residuals]
            J = []
            for Fi in residuals:
                row = []
                # a residual without the unknown among its coefficients has no block for
                # it; only the others need the (costly) expansion of the derivative
                present = ufl.algorithms.extract_coefficients(Fi)
                for uj in self.unknowns:
                    if uj not in present:
                        row.append(None)
                        continue
                    dF = ufl.derivative(Fi, uj, ufl.TrialFunction(uj.function_space))
                    row.append(dF if _nonzero(dF) else None)
                J.append(row)
            for i, row in enumerate(J):
                if row[i] is None:
                    raise ValueError(f"residual {i} does not depend on its own unknown")
            self.J = [[None if a is None else compat.form(a, opts)
                       for a in row] for row in J]
        self.terms = list(global_terms or [])
        self.matrix_listeners = []
        # one field, no global unknowns: a blocked (BAIJ, 3x3 blocks) matrix fills several
        # times faster than AIJ (docs/benchmarks.md)
        self._single = len(self.unknowns) == 1 and not self.terms
        self.A = compat.create_matrix(self.J[0][0], "baij") if self._single else \
            compat.create_matrix_block(self.J)
        self.b = compat.create_vector_block(self.F)
        self.x = compat.create_vector_block(self.F)
        self._sizes = [u.function_space.dofmap.index_map.size_local *
                       u.function_space.dofmap.index_map_bs for u in self.unknowns]
        # the residual without lifting: one vector per field (see residual); with Dirichlet
        # conditions, the lifting's x0 is the ghosted copy _xf of the iterate
        self._parts = [compat.create_vector(Fi) for Fi in self.F]
        self._field_bcs = [[bc for bc in self.bcs if compat.bc_applies(bc, u.function_space)]
                           for u in self.unknowns]
        self._xf = compat.create_vector_block(self.F) if self.bcs else None
        self._g = [np.empty_like(u.x.array) for u in self.unknowns]  # see _holds_bcs
        if self.terms:
            self._border()

    # -- global unknowns ----------------------------------------------------------------
    def field_global_indices(self, field: int, local_dofs: np.ndarray) -> np.ndarray:
        """Global rows of local (unrolled) DOFs of field ``field`` in the monolithic vector."""
        return self._lg[self._local_offsets[field] + np.asarray(local_dofs, dtype=np.int64)]

    def owned_dofs(self, field: int, local_dofs: np.ndarray) -> np.ndarray:
        """The subset of local (unrolled) DOFs owned by this rank."""
        d = np.asarray(local_dofs)
        return d[d < self._sizes[field]]

    def _border(self) -> None:
        """Build the bordered matrix and vectors for the global terms."""
        comm = self.unknowns[0].function_space.mesh.comm
        self.comm = comm
        Af = self.A
        rmap, _ = Af.getLGMap()
        self._lg = np.asarray(rmap.indices, dtype=np.int64)
        offs, off = [], 0
        for u in self.unknowns:
            im = u.function_space.dofmap.index_map
            offs.append(off)
            off += (im.size_local + im.num_ghosts) * u.function_space.dofmap.index_map_bs
        self._local_offsets = offs
        self.n_fields_global = Af.getSize()[0]
        self.n_global = 0
        for term in self.terms:
            term.bind(self, self.n_fields_global + self.n_global)
            self.n_global += term.size
        last = comm.rank == comm.size - 1
        self._tail = self.n_global if last else 0
        n_own = Af.getLocalSize()[0] + self._tail
        N = self.n_fields_global + self.n_global
        # field pattern from one assembly, then the union with the terms' blocks
        compat.assemble_matrix_block(Af, self.J, self.bcs)
        ai, aj, _ = Af.getValuesCSR()
        self._field_csr = (np.repeat(np.arange(len(ai) - 1), np.diff(ai)).astype(np.int64),
                           np.asarray(aj, np.int64))
        self._r0 = Af.getOwnershipRange()[0]
        self._ranges = np.array(comm.allgather(self._r0))
        self._n_own = n_own
        lg = np.concatenate([self._lg, np.arange(self.n_fields_global, N, dtype=np.int64)])
        self._lgmap = PETSc.LGMap().create(lg.astype(PETSc.IntType), comm=comm)
        self.matrix_builds = 0
        self._pattern_stale = False
        self._build_matrix()
        self._retired: PETSc.Mat | None = None   # the previous matrix (see _build_matrix)
        self._bf = self.b
        self.b = self.A.createVecLeft()
        self.x = self.A.createVecRight()
        self._field_bc_rows = self._bc_global_rows()

    def request_pattern_update(self) -> None:
        """A global term's ``pattern()`` changed (contact candidates): the matrix is rebuilt
        with the new pattern at the next Jacobian assembly (a collective decision)."""
        self._pattern_stale = True

    def _build_matrix(self) -> None:
        """A new bordered matrix ``self.A`` preallocated with the field pattern united with
        the terms' current ``pattern()`` blocks; the ``matrix_listeners`` rebind it (SNES
        then sets up its LU afresh). A new matrix, not a re-preallocation in place: with
        PETSc 3.22 the MUMPS factorization of a distributed matrix re-preallocated in place
        crashes. The previous matrix is kept until the next build, as the SNES callback that
        asked for this one still holds it. Collective."""
        comm, N = self.comm, self.n_fields_global + self.n_global
        blocks = [(np.asarray(r, np.int64), np.asarray(c, np.int64))
                  for term in self.terms for r, c in term.pattern()]
        er = np.concatenate([np.repeat(r, len(c)) for r, c in blocks] or [np.zeros(0, np.int64)])
        ec = np.concatenate([np.tile(c, len(r)) for r, c in blocks] or [np.zeros(0, np.int64)])
        # send each extra entry to the rank owning its row
        owner = np.searchsorted(self._ranges, er, side="right") - 1
        owner[er >= self.n_fields_global] = comm.size - 1
        recv = comm.alltoall([(er[owner == r], ec[owner == r]) for r in range(comm.size)])
        rows = np.concatenate([self._field_csr[0]] + [r - self._r0 for r, _ in recv])
        cols = np.concatenate([self._field_csr[1]] + [c for _, c in recv])
        keys = np.unique(rows * N + cols)
        indptr = np.zeros(self._n_own + 1, dtype=np.int64)
        np.cumsum(np.bincount(keys // N, minlength=self._n_own), out=indptr[1:])
        A = PETSc.Mat().createAIJ(((self._n_own, N), (self._n_own, N)), comm=comm)
        A.setPreallocationCSR((indptr.astype(PETSc.IntType), (keys % N).astype(PETSc.IntType)))
        A.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, True)
        A.setOption(PETSc.Mat.Option.KEEP_NONZERO_PATTERN, True)
        A.setLGMap(self._lgmap, self._lgmap)
        self._retired, self.A = self.A, A
        self.matrix_builds += 1
        self._pattern_stale = False
        for listener in self.matrix_listeners:
            listener(A)

    def _bc_global_rows(self) -> np.ndarray:
        """Owned global rows of the field Dirichlet DOFs."""
        rows = []
        for i, u in enumerate(self.unknowns):
            for bc in self.bcs:
                if compat.bc_applies(bc, u.function_space):
                    # dof_indices()[1] counts ghosts too for blocked spaces in 0.5.2
                    dofs = self.owned_dofs(i, bc.dof_indices()[0])
                    rows.append(self.field_global_indices(i, dofs))
        return np.concatenate(rows) if rows else np.zeros(0, np.int64)

    def _global_values(self) -> np.ndarray:
        return np.concatenate([t.values() for t in self.terms]) if self.terms else np.zeros(0)

    def _set_global_values(self, g: np.ndarray) -> None:
        k = 0
        for t in self.terms:
            t.set_values(g[k:k + t.size])
            k += t.size

    # -- state <-> vector ----------------------------------------------------------------
    def apply_bcs(self) -> None:
        """Set the Dirichlet values into the unknown Functions."""
        for u in self.unknowns:
            vec = compat.petsc_vec(u)
            compat.set_bc(vec.array_w, [bc for bc in self.bcs
                                     if compat.bc_applies(bc, u.function_space)])
            u.x.scatter_forward()

    def _gather_fields(self, x: PETSc.Vec) -> int:
        arr = x.getArray(readonly=False)
        offset = 0
        for u, n in zip(self.unknowns, self._sizes):
            arr[offset:offset + n] = u.x.array[:n]
            offset += n
        return offset

    def gather(self, x: PETSc.Vec) -> None:
        """x <- owned values of the unknowns (block layout, then the global unknowns)."""
        offset = self._gather_fields(x)
        if not self.terms:
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        elif self._tail:
            x.getArray(readonly=False)[offset:] = self._global_values()

    def scatter(self, x: PETSc.Vec) -> None:
        """unknowns <- x (owned part), ghosts updated; global unknowns broadcast."""
        arr = x.getArray(readonly=True)
        offset = 0
        for u, n in zip(self.unknowns, self._sizes):
            u.x.array[:n] = arr[offset:offset + n]
            u.x.scatter_forward()
            offset += n
        if self.terms and self.n_global:  # size-0 terms (contact) have nothing to broadcast
            g = arr[offset:].copy() if self._tail else None
            self._set_global_values(self.comm.bcast(g, root=self.comm.size - 1))

    # -- SNES callbacks -----------------------------------------------------------------
    def _holds_bcs(self) -> bool:
        """True if every Dirichlet DOF of the unknowns holds its value g exactly, on every
        rank (as after :meth:`apply_bcs`, and through Newton, whose corrections are 0 on
        the identity rows): the lifting then adds A (g - x) = 0."""
        ok = True
        for u, bcs, g in zip(self.unknowns, self._field_bcs, self._g):
            if bcs:
                g[:] = u.x.array
                compat.set_bc(g, bcs)
                ok = ok and np.array_equal(g, u.x.array)
        comm = self.unknowns[0].function_space.mesh.comm
        return ok if comm.size == 1 else comm.allreduce(ok, op=MPI.LAND)

    def residual(self, snes, x: PETSc.Vec, b: PETSc.Vec) -> None:
        """SNES function callback: b = F(x), BC rows = x - g."""
        with profiling.timed("assemble_residual"):
            self.scatter(x)
            if not self.bcs or self._holds_bcs():
                # no lifting: DOLFINx's block assembly packs the coefficients of every
                # Jacobian block for it, to add nothing here
                if self.terms:
                    b.zeroEntries()     # the global unknowns' rows, added to below
                compat.assemble_vector_fields(b, self.F, self._parts)
                if self.bcs:
                    arr, offset = b.getArray(readonly=False), 0
                    for u, bcs, n in zip(self.unknowns, self._field_bcs, self._sizes):
                        compat.set_bc(arr[offset:offset + n], bcs, u.x.array, -1.0)
                        offset += n
            else:
                # x is read only inside SNES (PETSc >= 3.20 locks it): its ghosted copy _xf
                # carries the lifting's x0
                self._gather_fields(self._xf)
                self._xf.ghostUpdate(addv=PETSc.InsertMode.INSERT,
                                     mode=PETSc.ScatterMode.FORWARD)
                fields = self._bf if self.terms else b
                compat.assemble_vector_block(fields, self.F, self.J, self.bcs, x0=self._xf,
                                             scale=-1.0)
                if self.terms:
                    b.zeroEntries()
                    n = sum(self._sizes)
                    b.getArray(readonly=False)[:n] = self._bf.getArray(readonly=True)[:n]
            if not self.terms:
                return
            for term in self.terms:
                rows, _ = term.contribute(jacobian=False)
                for idx, vals in rows:
                    b.setValues(np.asarray(idx, PETSc.IntType), vals, PETSc.InsertMode.ADD)
            b.assemble()
            self._zero_rows(b)

    def _prescribed_rows(self) -> np.ndarray:
        rows = [self._field_bc_rows]
        if self._tail:
            rows += [t.prescribed() for t in self.terms]
        return np.concatenate(rows).astype(PETSc.IntType)

    def _zero_rows(self, b: PETSc.Vec) -> None:
        rows = self._prescribed_rows()
        r0 = b.getOwnershipRange()[0]
        b.getArray(readonly=False)[rows - r0] = 0.0

    def jacobian(self, snes, x: PETSc.Vec, A: PETSc.Mat, P: PETSc.Mat) -> None:
        """SNES Jacobian callback: exact block Jacobian, identity on BC rows. If the terms'
        pattern changed, the Jacobian goes into the new ``self.A`` in place of ``A``/``P``."""
        with profiling.timed("assemble_jacobian"):
            self.scatter(x)
            # the terms first: evaluating them may change their pattern (contact)
            blocks = [b for term in self.terms for b in term.contribute(jacobian=True)[1]]
            if self.terms and self.comm.allreduce(self._pattern_stale, op=MPI.LOR):
                old = self.A.handle    # SNES passes new Python wrappers of its Mat
                self._build_matrix()
                A, P = (self.A if M.handle == old else M for M in (A, P))
            with profiling.timed("jacobian_kernels"):  # DOLFINx's share (profiling.py)
                if self._single:
                    compat.assemble_matrix_into(P, self.J[0][0], self.bcs)
                else:
                    compat.assemble_matrix_block(P, self.J, self.bcs, final=not self.terms)
            if self.terms:
                for rows, cols, vals in blocks:
                    # 2-d rows/cols: a batch of small blocks (rows[k], cols[k], vals[k])
                    add = P.setValuesRCV if np.ndim(rows) == 2 else P.setValues
                    add(np.ascontiguousarray(rows, PETSc.IntType),
                        np.ascontiguousarray(cols, PETSc.IntType),
                        np.ascontiguousarray(vals), PETSc.InsertMode.ADD)
                P.assemble()
                P.zeroRows(self._prescribed_rows(), diag=1.0)
            if A is not P:
                A.assemble()

    @property
    def size(self) -> int:
        """Global number of unknowns."""
        return self.x.getSize()
