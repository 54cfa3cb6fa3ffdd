"""The time loop: monolithic Newton per step, step rejection and retry, outputs as it goes.

A ``Simulation`` owns the integrator states of the unknown fields, one MonolithicSystem and
one NewtonSolver. A step that fails to converge is rejected and retried with half the step;
after ``grow_after`` accepted steps the step is doubled back toward the requested one. A run
that cannot go on stops with the reason in ``status`` and leaves its outputs readable.

With ``tol`` set, the step size is also controlled by the local error estimate of the
second-order fields (Noels et al. [55]): a step whose estimate exceeds ``tol`` is rejected,
and every step is resized by h_new = h * min(1.5, max(0.2, 0.8 (tol/err)^(1/3))), never beyond
the requested dt.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from dolfinx import common
from mpi4py import MPI

from .assembly import MonolithicSystem
from .integrators import GeneralizedAlpha, ThetaMethod
from .newton import NewtonSolver

log = logging.getLogger(__name__)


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


class Simulation:
    """Step the coupled system from t0 to t_end.

    ``integrators``: GeneralizedAlpha / ThetaMethod states of the unknowns, in the order of
    ``system.unknowns``. ``before_step(t_new)`` updates time-dependent data (loads,
    prescribed motions, Dirichlet values); ``after_step(t)`` records outputs.
    """

    def __init__(self, system: MonolithicSystem,
                 integrators: Sequence[GeneralizedAlpha | ThetaMethod],
                 before_step: Callable[[float], None] | None = None,
                 after_step: Callable[[float], None] | None = None,
                 prefix: str = "rftc_", newton_options: dict | None = None,
                 stages: Sequence[NewtonSolver] | None = None) -> None:
        self.system = system
        self.integrators = list(integrators)
        # ``stages``: Newton solves done in turn each step (a staggered scheme); by default
        # one monolithic solve of ``system``
        self.stages = list(stages) if stages else [
            NewtonSolver(system, prefix=prefix, options=newton_options)]
        self.newton = self.stages[-1]
        self.before_step = before_step or (lambda t: None)
        self.after_step = after_step or (lambda t: None)
        self.stats = RunStats()
        self.comm: MPI.Comm = system.x.getComm().tompi4py()

    def local_error(self) -> float:
        """Largest local error estimate over the second-order integrators and ranks."""
        errs = [it.local_error() for it in self.integrators if hasattr(it, "local_error")]
        return self.comm.allreduce(max(errs, default=0.0), op=MPI.MAX)

    def run(self, t0: float, t_end: float, dt: float, dt_min: float | None = None,
            grow_after: int = 4, progress: Callable[[float], None] | None = None,
            tol: float | None = None) -> RunStats:
        """Integrate to t_end with target (maximum) step dt; returns the run statistics."""
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        if tol is not None and not tol > 0:
            raise ValueError(f"error tolerance must be positive, got {tol!r}")
        if not t_end > t0:
            raise ValueError(f"t_end ({t_end!r}) must exceed the start time ({t0!r})")
        dt_min = dt * 2.0**-12 if dt_min is None else dt_min
        st = self.stats
        st.status = "running"
        start = time.perf_counter()
        t, h, good = t0, dt, 0
        h_solved = None
        st.t = t
        try:
            while t_end - t > 1e-9 * dt:
                h_step = min(h, t_end - t)
                if t_end - (t + h_step) < 1e-6 * h_step:  # no sliver of a last step
                    h_step = t_end - t
                for it in self.integrators:
                    it.prepare(h_step)
                self.before_step(t + h_step)
                if h_step != h_solved:  # the Jacobian's inertia scales with 1/h^2
                    for newton in self.stages:
                        newton.request_refresh()
                    h_solved = h_step
                for newton in self.stages:
                    with common.Timer("~rftc: newton"):
                        rep = newton.solve()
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
                if tol is not None:
                    err = self.local_error()
                    factor = min(1.5, max(0.2, 0.8 * (tol / err) ** (1.0 / 3.0))) \
                        if err > 0 else 2.0
                    if err > tol and h_step * factor >= dt_min:
                        st.rejected_steps += 1
                        st.error_rejections += 1
                        for it in self.integrators:
                            it.restore()
                        h = h_step * factor
                        continue
                    h = min(dt, h_step * factor)
                for it in self.integrators:
                    it.update()
                t += h_step
                st.t = t
                st.steps += 1
                st.dt_min = min(st.dt_min, h_step)
                st.dt_max = max(st.dt_max, h_step)
                self.after_step(t)
                if progress is not None:
                    progress(t)
                good += 1
                if tol is None and h < dt and good >= grow_after:
                    h, good = min(dt, 2.0 * h), 0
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
