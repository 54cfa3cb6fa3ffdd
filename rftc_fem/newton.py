"""Newton's method on a MonolithicSystem through PETSc SNES (Eqs. 70-74).

Defaults: Newton with no line search and a direct LU solve (MUMPS, or PETSc's own LU where
it is cheaper: below). Convergence (Eq. 74),
checked by :meth:`NewtonSolver._converged`:

- the residual has reached its **round-off floor**: ||F|| <= ``floor_factor`` * eps *
  || |J| |x| ||, the size of the rounding error made when F is summed from terms J_ij x_j
  (internal forces, inertia, constraint rows) -- below it an iteration only polishes
  round-off;
- or the correction is small relative to the state (``-snes_stol``, the incremental
  criterion of Eq. 74), or the residual has dropped by ``-snes_rtol``, or below a
  user-given ``-snes_atol`` (none by default).

**Modified Newton** (``jacobian_reuse``, one of :data:`REUSE_MODES`): ``"no"`` is full
Newton (the default); ``"step"`` assembles a fresh Jacobian at each step's first iteration
and keeps its factorization for the step's later iterations while that is cheaper; ``"yes"``
keeps it across steps too. A scene passes ``options={"jacobian_reuse": "step"}`` where it
was shown to keep the probes (scripts/bench/bench_newton.py, docs/benchmarks.md). After each iteration with a kept
Jacobian the rate r = ||F_k|| / ||F_{k-1}|| predicts the iterations still needed to
reach the criteria; when they cost more than a refresh (assembly + factorization,
``REFRESH_COST`` kept iterations) plus ~2 Newton iterations, or r >= ``max_rate``, a fresh
Jacobian is assembled. A call of :meth:`request_refresh` (the step size or a contact active
set changed) brings one at the next iteration, and a solve that fails with a kept Jacobian
is redone from its start with full Newton. With a kept Jacobian only the residual criteria
end a solve (||dx|| bounds the error only after a fresh one).

**The LU package** (``pc_factor_mat_solver_type``): MUMPS, except on one rank for a system
of at most ``NATIVE_LU_MAX`` unknowns, without global unknowns (no multipliers, so no zero
diagonal), whose Jacobian is kept across steps (``"yes"``). There the back solves dominate,
and PETSc's own LU solves 3.1-26x faster up to 2100 unknowns; its factorization, rarer
there, is as fast as MUMPS's at 1000 unknowns and 1.8-2.9x slower from 2100 to 25 740
(scripts/bench/bench_lu.py, docs/benchmarks.md, "The LU package"). MUMPS runs without its
scaling (``mat_mumps_icntl_8`` 0): the same step to round-off for a quarter to a third less
per factorization on the scenes' matrices, at the price of a larger residual of the linear
solve on large meshes (docs/benchmarks.md, "The LU package").

Every ``-<prefix>snes_*``, ``-<prefix>ksp_*`` and ``-<prefix>pc_*`` option from the command
line overrides the defaults, and ``-<prefix>jacobian_reuse no|step|yes``,
``-<prefix>jacobian_max_rate``,
``-<prefix>jacobian_refresh_cost``, ``-<prefix>floor_factor`` set the strategy.
"""
from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
from petsc4py import PETSc

from .assembly import MonolithicSystem

log = logging.getLogger(__name__)

DEFAULT_OPTIONS = {
    "snes_type": "newtonls",
    "snes_linesearch_type": "basic",
    "snes_rtol": 1e-10,
    "snes_stol": 1e-10,
    "snes_max_it": 25,
    "ksp_type": "preonly",
    "pc_type": "lu",
    # saddle-point systems (Lagrange multipliers) delay pivots: give MUMPS room for them
    "mat_mumps_icntl_14": 200,
    # no scaling: MUMPS's default (iterative row and column scaling, redone at every
    # factorization) is a quarter to a third of a factorization of the scenes' matrices
    # (~1000 unknowns, fill 1.25); without it the step changes by round-off only
    # (docs/benchmarks.md, "The LU package")
    "mat_mumps_icntl_8": 0,
}

LU_PACKAGE = "pc_factor_mat_solver_type"
NATIVE_LU_MAX = 5000   # unknowns; above, PETSc's LU factorizes > 2x slower than MUMPS

# Strategy defaults (see the module docstring). FLOOR_FACTOR: eps |J| |x| bounds the
# rounding error of every row's sum; the residual stagnates at ~0.2 of it in the scenes
# measured (docs/benchmarks.md), so 1 stops there without the polishing iteration
REUSE_MODES = ("no", "step", "yes")
JACOBIAN_REUSE = "no"
MAX_RATE = 0.9
# a refresh (assembly + factorization) in units of an iteration with a kept Jacobian
# (residual + back solve): measured 5 (deployment) to 8 (satellite), docs/benchmarks.md. A
# fixed number, not a timing, so that a run's iterations do not depend on the machine's load
REFRESH_COST = 6.0
FLOOR_FACTOR = 1.0
FLOOR_EVERY = 8
_EPS = float(np.finfo(float).eps)


def check_reuse(value) -> str:
    """The :data:`REUSE_MODES` entry of ``value`` (also a bool or 0/1: no/yes), else ValueError."""
    text = str(value).strip().lower()
    mode = {"0": "no", "false": "no", "1": "yes", "true": "yes"}.get(text, text)
    if mode not in REUSE_MODES:
        raise ValueError(f"jacobian_reuse must be one of {'|'.join(REUSE_MODES)}, "
                         f"got {value!r}")
    return mode


@dataclass
class NewtonReport:
    """Outcome of one nonlinear solve."""

    converged: bool
    iterations: int
    reason: str
    residual_norms: list[float] = field(default_factory=list)
    jacobians: int = 0


class NewtonSolver:
    """SNES on a MonolithicSystem, configured from ``DEFAULT_OPTIONS`` and the command line.

    ``jacobian_reuse``/``max_rate``/``floor_factor``: the strategy of the module docstring
    (None: the command-line option, else ``options["jacobian_reuse"]`` / the module default).
    ``lu_package``: the LU package in use, chosen when the solver is made.
    """

    def __init__(self, system: MonolithicSystem, prefix: str = "rftc_",
                 options: dict | None = None, jacobian_reuse: bool | str | None = None,
                 max_rate: float | None = None, floor_factor: float | None = None) -> None:
        self.system = system
        self.prefix = prefix
        opts = PETSc.Options()
        options = dict(options or {})
        # a scene's choice, not written to the (global) options database: the command line wins
        reuse = options.pop("jacobian_reuse", JACOBIAN_REUSE)
        if not opts.hasName("options_left"):  # options meant for solvers a scene lacks
            opts["options_left"] = 0
        self.jacobian_reuse = opts.getString(prefix + "jacobian_reuse", str(reuse)) \
            if jacobian_reuse is None else jacobian_reuse
        # the LU package: the command line's, else the scene's, else chosen for this system
        # (module docstring); in the (global) options database only while this solver's
        # KSP reads it (lu_in_options), since other systems with the same prefix read it
        comm = system.x.getComm()
        scene_lu = options.pop(LU_PACKAGE, None)
        lu = opts.getString(prefix + LU_PACKAGE) if opts.hasName(prefix + LU_PACKAGE) else \
            scene_lu or \
            ("petsc" if comm.getSize() == 1 and not system.terms and
             self.jacobian_reuse == "yes" and system.size <= NATIVE_LU_MAX else "mumps")
        for key, value in {**DEFAULT_OPTIONS, **options}.items():
            if not opts.hasName(prefix + key):
                opts[prefix + key] = value
        self.max_rate = float(opts.getReal(prefix + "jacobian_max_rate", MAX_RATE)) \
            if max_rate is None else float(max_rate)
        self.floor_factor = float(opts.getReal(prefix + "floor_factor", FLOOR_FACTOR)) \
            if floor_factor is None else float(floor_factor)
        # PETSc's divergence test, which a custom convergence test replaces (default 1e4)
        self.divtol = float(opts.getReal(prefix + "snes_divergence_tolerance", 1e4))
        self.refresh_cost = float(opts.getReal(prefix + "jacobian_refresh_cost", REFRESH_COST))
        if not self.refresh_cost > 0.0:
            raise ValueError(f"jacobian_refresh_cost must be positive, got {self.refresh_cost!r}")
        if not 0.0 < self.max_rate < 1.0:
            raise ValueError(f"jacobian_max_rate must lie in (0, 1), got {self.max_rate!r}")
        if not self.floor_factor >= 0.0:
            raise ValueError(f"floor_factor must be >= 0, got {self.floor_factor!r}")
        self.snes = PETSc.SNES().create(comm)
        self.snes.setOptionsPrefix(prefix)
        self.snes.setFunction(system.residual, system.b)
        self.snes.setJacobian(self._jacobian, system.A)
        system.matrix_listeners.append(self._rebind)
        self.snes.setConvergenceHistory(length=200, reset=True)
        self.lu_package = lu
        with self.lu_in_options():
            self.snes.setFromOptions()
            self.snes.getKSP().setFromOptions()
        self.snes.setConvergenceTest(self._converged)
        self.snes.setErrorIfNotConverged(False)
        self.total_iterations = 0
        self.total_jacobians = 0
        self._abs_x = system.A.createVecRight()
        self._abs_b = system.A.createVecLeft()
        self._have_jacobian = False   # a factorized Jacobian exists (kept across solves)
        self._refresh = True          # the next Jacobian request assembles
        self._rescale = True          # ... and re-estimates the round-off floor
        self._fresh = False           # the Jacobian used in this iteration is the current one
        self._stale_used = False      # this solve used a kept Jacobian
        self._rate = 0.0              # last contraction rate ||F_k|| / ||F_{k-1}||
        self._fnorms: list[float] = []
        self._jacs = 0
        self.floor = 0.0
        self._floor_age = 0

    @contextmanager
    def lu_in_options(self) -> Iterator[None]:
        """This solver's LU package in the options database while a KSP of its prefix reads
        them (``setFromOptions``): PETSc takes the factorization's ordering from the package
        named there (MUMPS: its own; a package set afterwards gets PETSc's nested dissection,
        other round-off). Removed again on exit, so that the next system with this prefix
        chooses its own."""
        opts = PETSc.Options()
        key = self.prefix + LU_PACKAGE
        added = not opts.hasName(key)
        if added:
            opts[key] = self.lu_package
        try:
            yield
        finally:
            if added:
                opts.delValue(key)

    # -- strategy -------------------------------------------------------------------------
    @property
    def jacobian_reuse(self) -> str:
        """One of :data:`REUSE_MODES` (set from any value :func:`check_reuse` takes)."""
        return self._reuse

    @jacobian_reuse.setter
    def jacobian_reuse(self, value) -> None:
        self._reuse = check_reuse(value)

    def request_refresh(self) -> None:
        """Assemble and factorize a fresh Jacobian at the next Newton iteration (call when
        the system changed discontinuously: step size, contact active set, ...); the
        round-off floor is estimated again with it."""
        self._refresh = self._rescale = True

    def _rebind(self, A: PETSc.Mat) -> None:
        """The system rebuilt its matrix (a new pattern): SNES assembles and factorizes that
        one from now on (its KSP takes it after this Jacobian evaluation)."""
        self.snes.setJacobian(self._jacobian, A)

    def _jacobian(self, snes, x: PETSc.Vec, J: PETSc.Mat, P: PETSc.Mat) -> None:
        """SNES Jacobian callback: assemble, or keep the factorized one (P untouched, so
        PETSc's PCSetUp keeps its factorization)."""
        if self.jacobian_reuse != "no" and self._have_jacobian and not self._refresh and \
                not self._worth_refreshing(snes.getIterationNumber()):
            self._fresh = False
            self._stale_used = True
            return
        self.system.jacobian(snes, x, J, P)
        # the floor's scale changes slowly (the state) or with a refresh request (the step
        # size): re-estimated then, and every FLOOR_EVERY-th Jacobian (not at each step's
        # fresh Jacobian of the "step" mode)
        if self._rescale or self._floor_age % FLOOR_EVERY == 0:
            self.floor = self._round_off_floor(x, self.system.A)
            self._floor_age = 0
        self._floor_age += 1
        self._have_jacobian, self._refresh, self._fresh = True, False, True
        self._rescale = False
        self._jacs += 1

    def _worth_refreshing(self, its: int) -> bool:
        """Refresh when the kept Jacobian's iterations to the target, at the last rate r,
        cost more than a refresh and the ~2 Newton iterations that then remain."""
        if its == 0:
            return False  # the first iteration measures the kept Jacobian's rate
        r = self._rate
        if r >= self.max_rate:
            return True
        target = max(self._target(), _EPS * self._fnorms[0])
        remaining = np.log(max(self._fnorms[-1] / target, 1.0)) / np.log(1.0 / max(r, 1e-300))
        return bool(remaining > self.refresh_cost + 2.0)

    def _target(self) -> float:
        """The residual norm that ends the solve (floor, atol, rtol criteria)."""
        rtol, atol, _, _ = self.snes.getTolerances()
        return max(atol, self.floor_factor * self.floor, rtol * self._fnorms[0])

    def _round_off_floor(self, x: PETSc.Vec, A: PETSc.Mat) -> float:
        """eps || |A| |x| ||_2: the rounding error of a residual summed from terms A_ij x_j."""
        ai, aj, av = A.getValuesCSR()
        xg = _gathered_abs(x, self._abs_x)
        rows = np.repeat(np.arange(len(ai) - 1), np.diff(ai))
        ax = np.bincount(rows, weights=np.abs(av) * xg[aj], minlength=len(ai) - 1)
        self._abs_b.getArray(readonly=False)[:] = ax
        return _EPS * self._abs_b.norm()

    def _converged(self, snes, its: int, norms) -> int:
        """SNES convergence test: floor, rtol, atol, stol (Eq. 74), max_it, divergence, NaN."""
        xnorm, ynorm, fnorm = (float(v) for v in norms)
        R = PETSc.SNES.ConvergedReason
        rtol, atol, stol, max_it = snes.getTolerances()
        if not np.isfinite(fnorm):
            return R.DIVERGED_FNORM_NAN
        rate = 0.0
        if its == 0:
            self._fnorms = [fnorm]
        else:
            prev = self._fnorms[-1]
            rate = fnorm / prev if prev > 0 else 0.0
            self._fnorms.append(fnorm)
        floor = self.floor_factor * self.floor
        if fnorm <= atol or fnorm <= floor:  # at the floor a rate measures round-off only
            return R.CONVERGED_FNORM_ABS
        if its == 0:
            return R.ITERATING
        self._rate = rate
        if self.divtol > 0 and fnorm > self.divtol * self._fnorms[0]:
            return R.DIVERGED_DTOL
        if fnorm <= rtol * self._fnorms[0]:
            return R.CONVERGED_FNORM_RELATIVE
        # the step criterion only after a fresh Jacobian: with a kept one ||dq|| says little
        # about the error (r/(1-r) ||dq||), and the residual criteria decide
        if self._fresh and ynorm < stol * xnorm:
            return R.CONVERGED_SNORM_RELATIVE
        if its >= max_it:
            return R.DIVERGED_MAX_IT
        return R.ITERATING

    # -- solve ----------------------------------------------------------------------------
    def solve(self) -> NewtonReport:
        """Solve from the current state of the unknowns; leave the result in them."""
        system = self.system
        system.apply_bcs()
        system.gather(system.x)
        self._jacs = 0
        self._stale_used = False
        if self.jacobian_reuse == "step":
            self._refresh = True
        start = system.x.copy() if self.jacobian_reuse != "no" else None
        its, reason, hist = self._snes_solve()
        if reason <= 0 and self._stale_used:
            log.info("Newton with a kept Jacobian failed (%s): full Newton from the start",
                     _REASONS.get(reason, reason))
            start.copy(system.x)
            self._refresh = True
            self._stale_used = False
            keep_reuse, self.jacobian_reuse = self.jacobian_reuse, "no"
            try:
                its2, reason, hist = self._snes_solve()
            finally:
                self.jacobian_reuse = keep_reuse
            its += its2
        if start is not None:
            start.destroy()
        self.total_iterations += its
        self.total_jacobians += self._jacs
        converged = reason > 0 and all(np.isfinite(hist))
        if converged:
            system.scatter(system.x)
        else:
            self._refresh = self._rescale = True  # the caller retries with another step
        return NewtonReport(converged, its, _REASONS.get(reason, str(reason)), hist, self._jacs)

    def _snes_solve(self) -> tuple[int, int, list[float]]:
        """One SNES solve from system.x: (iterations, reason, residual norms)."""
        try:
            self.snes.solve(None, self.system.x)
            reason = self.snes.getConvergedReason()
        except PETSc.Error as err:  # e.g. a zero pivot in the factorization
            log.warning("SNES raised %s", err)
            reason = -100
            self._have_jacobian = False
        its = self.snes.getIterationNumber()
        hist = [float(v) for v in self.snes.getConvergenceHistory()[0][: its + 1]]
        return its, reason, hist


def _gathered_abs(x: PETSc.Vec, out: PETSc.Vec) -> np.ndarray:
    """|x| on every rank (all global entries): the columns of this rank's matrix rows."""
    x.copy(out)
    out.abs()
    if x.getComm().getSize() == 1:
        return out.getArray(readonly=True).copy()
    scatter, full = PETSc.Scatter.toAll(out)
    scatter.scatter(out, full, PETSc.InsertMode.INSERT, PETSc.ScatterMode.FORWARD)
    values = full.getArray(readonly=True).copy()
    scatter.destroy()
    full.destroy()
    return values


_REASONS = {getattr(PETSc.SNES.ConvergedReason, k): k for k in dir(PETSc.SNES.ConvergedReason)
            if not k.startswith("_")}
_REASONS[-100] = "PETSC_ERROR"
