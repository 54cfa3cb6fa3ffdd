"""The time loop: monolithic Newton per step, step rejection and retry, outputs as it goes.

A ``Simulation`` owns the integrator states of the unknown fields, one MonolithicSystem and
one NewtonSolver. A step that fails to converge is rejected and retried with half the step;
after ``grow_after`` accepted steps the step is doubled back toward the requested one. A run
that cannot go on stops with the reason in ``status`` and leaves its outputs readable.

With ``tol`` set, the step size is also controlled by the local error estimates of every
field (rftc_fem/integrators.py): the mechanical ones (Noels et al. [55]) in metres against
``tol``, an ANCF slope and a rigid body's angle by the displacement they make; the
temperatures against ``tol_temperature`` (K) or, without it, by the displacement their
error makes through thermal strain, against ``tol``. E is the largest estimate over its
tolerance; a step with E > 1 is rejected, and every step is resized by
h_new = h * min(1.5, max(0.2, 0.8 E^(-1/3))), never beyond the requested dt; an accepted
step whose factor lies in ``KEEP`` keeps its size (0.26 < E <= 0.70), so that Newton can
keep its Jacobian, whose inertia part scales with 1/h^2 (rftc_fem/newton.py). An adaptive
run starts at dt / 64 (the temperatures' estimate needs two past states; the growth of at
most 1.5 a step then reaches dt in 11 steps). The multipliers are algebraic unknowns and
have no estimate of their own (as index-3 DAE codes leave them out of the error test):
their effect, the reactions, moves the bodies and plates they join, and that is estimated.

Step limiters (by default every integrator or global term with a ``max_step()`` method, e.g.
``Contact``, which resolves impacts) are asked after each converged Newton solve for the
largest step the trial state admits; a longer step is rejected and retried at that size (not
below dt_min), and grows back like a step halved after a Newton failure. An adaptive run also
takes no step longer than its ``forecasts`` allow (objects with ``next_step()``, asked before
each step: the shadow, whose one-step lag no error estimate sees; rftc_fem/shadow.py).

Newton's start in each step is the integrators' predictor (rftc_fem/integrators.py); the
command-line option ``-<prefix>predictor velocity|state`` sets it for every generalized-alpha
state of the run (``state``, q_n, for stiff plates in large rotation: docs/benchmarks.md).

Hooks are lists: ``before_step`` (time-dependent data of the step being solved) and
``after_step`` (work on an accepted step, outputs); a caller adds its own with ``append``.
A scene is usually built by ``rftc_fem.model.Model``, which fills them from the roles of the
objects added to it.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Callable, Sequence

Hook = Callable[[float], None]

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from . import profiling
from .assembly import MonolithicSystem
from .integrators import (AlphaArrays, GeneralizedAlpha, ThetaMethod, Tolerance,
                          check_predictor)
from .joints import Multipliers
from .newton import NewtonSolver

log = logging.getLogger(__name__)

KEEP = (0.9, 1.25)  # step factors of an accepted adaptive step that leave the step as it is


class StopRequest:
    """A signal that asked the run to stop while a step was being solved.

    An exception raised inside a PETSc callback (the residual or Jacobian of a solve) turns
    into a PETSc error on PETSc 3.22, so the command line's handler only records the signal
    while ``solving``; the time loop raises KeyboardInterrupt once the solve has returned.
    """

    signal: str | None = None
    solving: bool = False


STOP = StopRequest()


@dataclass
class RunStats:
    """Counters reported in summary.json."""

    steps: int = 0
    rejected_steps: int = 0
    newton_iterations: int = 0
    status: str = "not started"
    t: float = 0.0
    wall_time_s: float = 0.0
    dt_min: float = np.inf
    dt_max: float = 0.0
    max_newton_iterations: int = 0
    error_rejections: int = 0
    limited_steps: int = 0
    forecast_steps: int = 0      # adaptive steps shortened by a forecast (the shadow)


@dataclass
class LoopState:
    """Where the time loop stands after an accepted step: time, next step size, accepted
    steps since the last change of step size (for the growth after ``grow_after``)."""

    t: float
    h: float
    good: int = 0


class Simulation:
    """Step the coupled system from t0 to t_end.

    ``integrators``: GeneralizedAlpha / ThetaMethod states of the unknowns, in the order of
    ``system.unknowns`` (and other time-stepped state, e.g. the contact history).
    ``before_step``: hooks ``f(t_new)`` called in order before each step is solved (loads,
    prescribed motions, Dirichlet values); ``after_step``: hooks ``f(t)`` called in order
    after each accepted step (the shadow update, outputs). ``limiters``: objects with
    ``max_step()`` (default: the integrators and global terms that have one); ``forecasts``:
    objects with ``next_step()``, which bound an adaptive run's steps.
    ``state_holders``: objects with ``state()`` / ``set_state()`` whose state the hooks keep
    (e.g. the shadow field c_s), checkpointed with the integrators (rftc_fem/checkpoint.py).
    """

    def __init__(self, system: MonolithicSystem,
                 integrators: Sequence[GeneralizedAlpha | ThetaMethod],
                 before_step: Sequence[Hook] | Hook = (),
                 after_step: Sequence[Hook] | Hook = (),
                 prefix: str = "rftc_", newton_options: dict | None = None,
                 stages: Sequence[NewtonSolver] | None = None,
                 limiters: Sequence | None = None, forecasts: Sequence = (),
                 state_holders: Sequence = ()) -> None:
        self.system = system
        self.integrators = list(integrators)
        # ``stages``: Newton solves done in turn each step (a staggered scheme); by default
        # one monolithic solve of ``system``
        self.stages = list(stages) if stages else [
            NewtonSolver(system, prefix=prefix, options=newton_options)]
        self.newton = self.stages[-1]
        opts = PETSc.Options()
        if opts.hasName(prefix + "predictor"):
            predictor = check_predictor(opts.getString(prefix + "predictor"))
            for it in self.integrators:
                if isinstance(it, AlphaArrays):
                    it.predictor = predictor
        self.before_step: list[Hook] = [before_step] if callable(before_step) \
            else list(before_step)
        self.after_step: list[Hook] = [after_step] if callable(after_step) else list(after_step)
        self.stats = RunStats()
        self.loop: LoopState | None = None
        self.state_holders: list = list(state_holders)
        self.comm: MPI.Comm = system.x.getComm().tompi4py()
        if limiters is None:
            limiters = [o for o in (*self.integrators, *system.terms) if hasattr(o, "max_step")]
        self.limiters = [o for k, o in enumerate(limiters)
                         if not any(o is other for other in limiters[:k])]
        self.forecasts = list(forecasts)

    def _before(self, t: float) -> None:
        for hook in self.before_step:
            hook(t)

    def _after(self, t: float) -> None:
        for hook in self.after_step:
            hook(t)

    def state(self) -> dict[str, np.ndarray]:
        """Loop state and run counters (checkpoint); integrators hold the fields' history."""
        loop = self.loop or LoopState(np.nan, np.nan)  # NaN: not started
        out = {"loop_t": np.float64(loop.t), "loop_h": np.float64(loop.h),
               "loop_good": np.int64(loop.good)}
        for name, value in vars(self.stats).items():
            if name not in ("status", "wall_time_s"):
                out[f"stats_{name}"] = np.asarray(value)
        return out

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`state`: the next ``run(..., resume=True)`` continues from it."""
        self.loop = LoopState(float(state["loop_t"]), float(state["loop_h"]),
                              int(state["loop_good"]))
        for name, value in vars(self.stats).items():
            if name not in ("status", "wall_time_s"):
                setattr(self.stats, name, type(value)(state[f"stats_{name}"]))

    def local_error(self, tol: Tolerance) -> float:
        """Largest local error estimate over its tolerance, over the integrators and ranks."""
        errs = [it.local_error(tol) for it in self.integrators if hasattr(it, "local_error")]
        return self.comm.allreduce(max(errs, default=0.0), op=MPI.MAX)

    def initial_accelerations(self, t0: float = 0.0, tau: float = 1e-4) -> None:
        """Consistent qdd_0 and lambda_0 at t0 for the current q_0, qd_0 of every
        generalized-alpha state (fields and rigid bodies), also for a system that starts in
        motion: solves

            M qdd_0 + Phi_q^T lambda_0 = Q(q_0, qd_0),
            Phi_q qdd_0 = -d^2/dt^2 Phi(q_0 + qd_0 t, t) at t = t0

        (the acceleration-level constraint, whose right side holds the Phi_qq, Phi_qt and
        Phi_tt terms; taken by central differences of step ``tau`` along the constant-velocity
        path, exact for constraints quadratic in t). Prescribed coordinates and Dirichlet DOFs
        get the second difference of their prescribed values, temperatures are held. M and
        Phi_q come from the Newton matrix (Eq. 72) at beta' = 1 and 0 (gamma' = 0), which is
        affine in beta' at q = q_hat. Sets a_0 = qdd_0 and the multipliers to lambda_0."""
        system, alphas = self.system, [it for it in self.integrators
                                       if isinstance(it, AlphaArrays)]
        x0, b, vx = system.x.duplicate(), system.b.duplicate(), system.x.duplicate()
        self._before(t0)
        system.apply_bcs()
        system.gather(x0)
        fields = {id(al.function): al for al in alphas if isinstance(al, GeneralizedAlpha)}
        saved = [u.x.array.copy() for u in system.unknowns]
        saved_q = [al.q.copy() for al in alphas]
        for u in system.unknowns:        # velocity in the monolithic layout, 0 elsewhere
            u.x.array[:] = fields[id(u)].v_n if id(u) in fields else 0.0
        for al in alphas:
            al.q[:] = al.v_n
        system.gather(vx)
        lam = vx.duplicate()             # 1 on the multiplier rows
        r0, r1 = lam.getOwnershipRange()
        for term in system.terms:
            if isinstance(term, Multipliers):
                rows = np.arange(term.offset, term.offset + term.size)
                lam.getArray(readonly=False)[rows[(rows >= r0) & (rows < r1)] - r0] = 1.0
        free = lam.copy()
        free.scale(-1.0)
        free.shift(1.0)
        vx.pointwiseMult(vx, free)
        for u, a in zip(system.unknowns, saved):
            u.x.array[:] = a
        for al, q in zip(alphas, saved_q):
            al.q[:] = q
        # q = q_hat = q_0, qdd(q) = beta' (q - q_0), qd = qd_0
        for al in alphas:
            al.q_hat[:] = al.q
            al.v_hat[:] = al.v_n
            al.acc_hat[:] = 0.0
        mats = []
        for beta_p in (1.0, 0.0):
            for al in alphas:
                al.beta_p, al.gamma_p = beta_p, 0.0
                if isinstance(al, GeneralizedAlpha):
                    al._beta_c.value, al._gamma_c.value = beta_p, 0.0
            system.jacobian(None, x0, system.A, system.A)
            mats.append(system.A.copy())
        A, J0 = mats
        A.axpy(-1.0, J0, structure=PETSc.Mat.Structure.SAME)            # M
        for left, right in ((lam, None), (None, lam)):                  # Phi_q, Phi_q^T
            G = J0.copy()
            G.diagonalScale(left, right)
            A.axpy(1.0, G, structure=PETSc.Mat.Structure.SAME)
            G.destroy()
        held = A.findZeroRows()          # Dirichlet, prescribed, temperature rows
        A.zeroRows(held, diag=1.0)
        system.residual(None, x0, b)
        rhs = b.copy()
        rhs.scale(-1.0)
        # second differences: constraint rows along q_0 + qd_0 t, held rows of their values
        xs = []
        for step in (-tau, 0.0, tau):
            self._before(t0 + step)
            system.apply_bcs()
            xh = x0.duplicate()
            system.gather(xh)
            xp = x0.copy()
            xp.axpy(step, vx)
            bp = b.duplicate()
            system.residual(None, xp, bp)
            xs.append((xh, bp))
        d2 = [xs[0][i].copy() for i in range(2)]
        for i in range(2):
            d2[i].axpy(-2.0, xs[1][i])
            d2[i].axpy(1.0, xs[2][i])
            d2[i].scale(1.0 / tau**2)
        r = rhs.getArray(readonly=False)
        on_lam = lam.getArray(readonly=True) > 0.5
        r[on_lam] = -d2[1].getArray(readonly=True)[on_lam]
        held_rows = held.getIndices() - r0
        r[held_rows] = d2[0].getArray(readonly=True)[held_rows]
        del r
        y = x0.duplicate()
        ksp = PETSc.KSP().create(A.getComm())  # the Newton solver's direct solve options
        ksp.setOptionsPrefix(self.newton.prefix)
        ksp.setOperators(A)
        with self.newton.lu_in_options():
            ksp.setFromOptions()
        ksp.solve(rhs, y)
        ksp.destroy()
        # y: qdd_0 of fields and bodies, lambda_0 - lambda on the multiplier rows
        lam_old = [t.values() for t in system.terms if isinstance(t, Multipliers)]
        system.scatter(y)
        qdd = {id(al): al.q.copy() for al in alphas}
        for t, old in zip([t for t in system.terms if isinstance(t, Multipliers)], lam_old):
            t.set_values(old + t.values())
        for u, a in zip(system.unknowns, saved):
            u.x.array[:] = a
        for al, q in zip(alphas, saved_q):
            al.q[:] = q
            al.set_initial(velocity=al.v_n.copy(), acceleration=qdd[id(al)])
        for it in self.integrators:      # drop trial states (contact) of the evaluations
            if not isinstance(it, AlphaArrays):
                it.restore()
        self._before(t0)
        for m in (A, J0, x0, b, vx, lam, free, rhs, y, *[v for pair in xs for v in pair], *d2):
            m.destroy()

    def max_step(self) -> float:
        """Smallest ``max_step()`` of the step limiters over ranks for the trial state."""
        if not self.limiters:
            return np.inf
        local = min(o.max_step() for o in self.limiters)
        return self.comm.allreduce(local, op=MPI.MIN)

    def next_step(self) -> float:
        """Smallest ``next_step()`` of the forecasts (each the same on every rank)."""
        return min((o.next_step() for o in self.forecasts), default=np.inf)

    def run(self, t0: float, t_end: float, dt: float, dt_min: float | None = None,
            grow_after: int = 4, progress: Callable[[float], None] | None = None,
            tol: float | None = None, resume: bool = False,
            tol_temperature: float | None = None) -> RunStats:
        """Integrate to t_end with target (maximum) step dt; returns the run statistics.

        ``tol`` (m), ``tol_temperature`` (K): the adaptive step's tolerances (module
        docstring); ``resume``: continue from ``self.loop`` (time, step size, growth counter
        restored by ``set_state``) instead of starting at t0 with dt (dt / 64 if adaptive)."""
        if resume and self.loop is None:
            raise RuntimeError("Simulation.run(resume=True) without a restored loop state")
        t0 = self.loop.t if resume else t0
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        if tol_temperature is not None and tol is None:
            raise ValueError("a temperature error tolerance needs the position tolerance too")
        tolerance = None if tol is None else Tolerance(tol, tol_temperature)
        if not t_end > t0:
            raise ValueError(f"t_end ({t_end!r}) must exceed the start time ({t0!r})")
        dt_min = dt * 2.0**-12 if dt_min is None else dt_min
        st = self.stats
        st.status = "running"
        start = time.perf_counter()
        t, h, good = (self.loop.t, self.loop.h, self.loop.good) if resume else \
            (t0, dt if tol is None else dt / 64.0, 0)
        self.loop = LoopState(t, h, good)
        h_solved = None
        st.t = t
        try:
            while t_end - t > 1e-9 * dt:
                h_step = min(h, t_end - t)
                if tolerance is not None:
                    forecast = max(self.next_step(), dt_min)
                    if h_step > forecast:
                        h_step = forecast
                        st.forecast_steps += 1
                if t_end - (t + h_step) < 1e-6 * h_step:  # no sliver of a last step
                    h_step = t_end - t
                for it in self.integrators:
                    it.prepare(h_step)
                self._before(t + h_step)
                if h_step != h_solved:  # the Jacobian's inertia scales with 1/h^2
                    for newton in self.stages:
                        newton.request_refresh()
                    h_solved = h_step
                for newton in self.stages:
                    STOP.solving = True
                    try:
                        with profiling.timed("newton"):
                            rep = newton.solve()
                    finally:
                        STOP.solving = False
                    if STOP.signal is not None:
                        raise KeyboardInterrupt(STOP.signal)
                    st.newton_iterations += rep.iterations
                    st.max_newton_iterations = max(st.max_newton_iterations, rep.iterations)
                    if not rep.converged:
                        break
                if not rep.converged:
                    st.rejected_steps += 1
                    for it in self.integrators:
                        it.restore()
                    log.info("step t=%.6g h=%.3g rejected (%s)", t, h_step, rep.reason)
                    h = 0.5 * h_step
                    good = 0
                    if h < dt_min:
                        st.status = (f"stopped: Newton did not converge at t={t:.6g} s even with "
                                     f"dt={h_step:.3g} s ({rep.reason})")
                        break
                    continue
                limit = max(self.max_step(), dt_min)
                if h_step > limit * (1.0 + 1e-9):
                    st.rejected_steps += 1
                    st.limited_steps += 1
                    for it in self.integrators:
                        it.restore()
                    h, good = limit, 0
                    continue
                if tolerance is not None:
                    err = self.local_error(tolerance)
                    factor = min(1.5, max(0.2, 0.8 * err ** (-1.0 / 3.0))) \
                        if err > 0 else 1.5
                    if err > 1.0 and h_step * factor >= dt_min:
                        st.rejected_steps += 1
                        st.error_rejections += 1
                        for it in self.integrators:
                            it.restore()
                        h = h_step * factor
                        continue
                    if not KEEP[0] <= factor < KEEP[1]:
                        h = min(dt, h_step * factor)
                for it in self.integrators:
                    it.update()
                t += h_step
                st.t = t
                st.steps += 1
                st.dt_min = min(st.dt_min, h_step)
                st.dt_max = max(st.dt_max, h_step)
                good += 1
                if tol is None and h < dt and good >= grow_after:
                    h, good = min(dt, 2.0 * h), 0
                self.loop = LoopState(t, h, good)
                self._after(t)
                if progress is not None:
                    progress(t)
            else:
                st.status = "completed"
        except KeyboardInterrupt:
            st.status = f"stopped: interrupted at t={t:.6g} s"
            raise
        finally:
            st.wall_time_s = time.perf_counter() - start
        return st


def solve_static(newton: NewtonSolver, set_load: Callable[[float], None], steps: int = 1,
                 after_step: Callable[[float], None] | None = None,
                 max_bisections: int = 8) -> RunStats:
    """Static equilibrium by load stepping: ``set_load(s)`` for s = 1/steps ... 1.

    A load step whose Newton solve fails is bisected (up to ``max_bisections`` times).
    """
    if int(steps) != steps or steps < 1:
        raise ValueError(f"load steps must be a positive integer, got {steps!r}")
    st = RunStats(status="running")
    start = time.perf_counter()
    system = newton.system
    saved = [u.x.array.copy() for u in system.unknowns]
    s, ds, level = 0.0, 1.0 / steps, 0
    while s < 1.0 - 1e-14:
        ds_step = min(ds, 1.0 - s)
        set_load(s + ds_step)
        rep = newton.solve()
        st.newton_iterations += rep.iterations
        if not rep.converged:
            st.rejected_steps += 1
            for u, a in zip(system.unknowns, saved):
                u.x.array[:] = a
            level += 1
            if level > max_bisections:
                st.status = f"stopped: no equilibrium at load factor {s + ds_step:.4g} ({rep.reason})"
                break
            ds = 0.5 * ds_step
            continue
        s += ds_step
        st.steps += 1
        st.t = s
        st.max_newton_iterations = max(st.max_newton_iterations, rep.iterations)
        saved = [u.x.array.copy() for u in system.unknowns]
        if after_step is not None:
            after_step(s)
    else:
        st.status = "completed"
    st.wall_time_s = time.perf_counter() - start
    return st
