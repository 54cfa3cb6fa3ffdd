"""Time discretisation of the unknown fields (paper Appendix, Eqs. 56-68).

``GeneralizedAlpha`` (Arnold & Bruels [53]) for second-order fields q (plate positions):
the equations of motion are enforced at t_{n+1} with

    (1 - a_m) a_{n+1} + a_m a_n = (1 - a_f) qdd_{n+1} + a_f qdd_n
    q_{n+1}  = q_n + h qd_n + h^2 (1/2 - beta) a_n + h^2 beta a_{n+1}        (57)
    qd_{n+1} = qd_n + h (1 - gamma) a_n + h gamma a_{n+1}                   (58)

with a_m, a_f, gamma, beta from rho_inf (61-62). The UFL expressions ``acceleration`` and
``velocity`` are linear in the unknown q_{n+1} with slopes beta', gamma' of Eq. (65), so
``ufl.derivative`` of a residual gives the Newton matrix of Eq. (72).

Variable steps: a_n approximates qdd(t_n + (a_m - a_f) h), so when the step changes from h to
h' the history is moved to the new offset, a_n <- qdd_n + (h'/h) (a_n - qdd_n) (first order in
the offset, which keeps the scheme second order on a varying step sequence; without it the
order drops to one). At rho_inf = 1 (a_m = a_f) a_n = qdd_n and nothing changes.

Newton's start (``predictor``): by default q_n + h qd_n (``"velocity"``), the
constant-velocity part of the predictor (56)-(57); ``"state"`` starts from q_n. The
acceleration terms of (57), h^2 (1/2 - beta) a_n + h^2 beta a_{n+1}, are left out: for the
unresolved modes (omega h >> 1) of a finite-element model they scale as (omega h)^2 and throw
the start far from the solution (docs/stability.md: at h = T/2 of a cantilever strip the
first residual is 7e7 instead of 4e-2). The velocity term scales as omega h and, in a large
rotation, stretches every fibre by |h qd_x|^2 / 2 (a straight-line step off the arc): on a
stiff-membrane plate in large rotation that start holds a membrane energy of the order of
the whole bending energy or more, and Newton wanders for 7-19 iterations and rejects steps,
where ``"state"`` needs 5-6 (docs/benchmarks.md, (b2)). The converged step does not depend
on the start.

``ThetaMethod`` for first-order fields p (temperatures), Eqs. (66-68):
M (p_{n+1} - p_n)/h + theta R(p_{n+1}) + (1 - theta) R(p_n) = 0.

Local error estimates (the adaptive step, rftc_fem/simulation.py), each against its
``Tolerance``:
- generalized-alpha: |(beta - 1/6) h^2 (qdd_{n+1} - qdd_n)| ([55]), per entry weighted into
  metres by ``weights`` (an ANCF slope by the largest displacement its shape function makes,
  a rigid body's angle by the arm to the farthest point of the scene);
- theta-method: the truncation error (1/2 - theta) h^2 p^(2) + (1/6 - theta/2) h^3 p^(3),
  with p^(2), p^(3) the second and third time derivatives from the divided differences of
  the accepted states p_{n-2}, p_{n-1}, p_n and the trial p_{n+1} (on any step sequence).
  Divided differences of the states, not of rates, also see the trapezoid's undamped
  (-1)^n ringing of a stiff mode (T1 of a thin plate: tau = rho c h^2 / (12 k)), which is
  an error of the step, not of the model. The entries are weighted into kelvin by
  ``weights`` (T1 by half the thickness: the face-to-mid-plane difference), or into metres
  by ``position_weights`` (the displacement a temperature error makes through thermal
  strain) when no temperature tolerance is given. The first two steps of a run have no
  p^(3) yet: an adaptive run starts small for them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dolfinx import fem

from .elements import dof_weights


@dataclass(frozen=True)
class Tolerance:
    """Local error tolerances of the adaptive step: ``position`` (m) for the mechanical
    fields; ``temperature`` (K) for the temperatures, or None: a temperature error is judged
    by the displacement it makes through thermal strain, against ``position``."""

    position: float
    temperature: float | None = None

    def __post_init__(self) -> None:
        for name in ("position", "temperature"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name} error tolerance must be positive, got {value!r}")


@dataclass(frozen=True)
class AlphaParameters:
    """Generalized-alpha parameters from the spectral radius at infinity (Eqs. 61-62)."""

    rho_inf: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.rho_inf <= 1.0:
            raise ValueError(f"rho_inf must lie in [0, 1], got {self.rho_inf!r}")

    @property
    def alpha_m(self) -> float:
        return (2.0 * self.rho_inf - 1.0) / (self.rho_inf + 1.0)

    @property
    def alpha_f(self) -> float:
        return self.rho_inf / (self.rho_inf + 1.0)

    @property
    def gamma(self) -> float:
        return 0.5 + self.alpha_f - self.alpha_m

    @property
    def beta(self) -> float:
        return 0.25 * (self.gamma + 0.5) ** 2


PREDICTORS = ("velocity", "state")


def check_predictor(predictor: str) -> str:
    """``predictor`` if it is one of :data:`PREDICTORS`, else ValueError."""
    if predictor not in PREDICTORS:
        raise ValueError(f"predictor must be one of {PREDICTORS}, got {predictor!r}")
    return predictor


class AlphaArrays:
    """Generalized-alpha state on plain arrays: ``q`` is a view of the Newton unknown.

    Holds q_n, qd_n, qdd_n, a_n and the step's q_hat, v_hat, acc_hat, so that
    qdd_{n+1} = beta' (q - q_hat) + acc_hat and qd_{n+1} = gamma' (q - q_hat) + v_hat.
    ``predictor``: Newton's start, one of :data:`PREDICTORS` (module docstring).
    """

    def __init__(self, q: np.ndarray, params: AlphaParameters, new=np.zeros_like,
                 predictor: str = "velocity") -> None:
        self.params = params
        self.predictor = check_predictor(predictor)
        self.q = q
        self.q_n, self.v_n, self.acc_n, self.a_n = (new(q) for _ in range(4))
        self.q_hat, self.v_hat, self.acc_hat = (new(q) for _ in range(3))
        self.v = new(q)   # qd_{n+1} after update()
        self.q_n[:] = q
        self.weights = np.ones(len(q))  # metres per unit of each entry's error (module doc)
        self.beta_p = 0.0   # beta' of Eq. (65)
        self.gamma_p = 0.0  # gamma' of Eq. (65)
        self.h = 0.0

    def set_initial(self, velocity: np.ndarray | None = None,
                    acceleration: np.ndarray | None = None) -> None:
        """Initial state q_0 = current q, qd_0, qdd_0 (a_0 = qdd_0)."""
        self.q_n[:] = self.q
        self.v_n[:] = 0.0 if velocity is None else velocity
        self.v[:] = self.v_n
        self.acc_n[:] = 0.0 if acceleration is None else acceleration
        self.a_n[:] = self.acc_n

    def prepare(self, h: float) -> None:
        """Set the step size h, the step's coefficients (Eqs. 57-58, 65) and Newton's start
        (q_n + h qd_n, or q_n) into q; a step size other than the last one moves a_n to the
        new offset (module docstring)."""
        if not h > 0.0:
            raise ValueError(f"time step must be positive, got {h!r}")
        p = self.params
        if self.h > 0.0 and h != self.h:
            self.a_n[:] = self.acc_n + (h / self.h) * (self.a_n - self.acc_n)
        self.h = h
        am, af, g, b = p.alpha_m, p.alpha_f, p.gamma, p.beta
        self.beta_p = (1.0 - am) / ((1.0 - af) * b * h * h)
        self.gamma_p = g / (b * h)
        self.q_hat[:] = self.q_n + h * self.v_n + h * h * (0.5 - b) * self.a_n
        self.v_hat[:] = self.v_n + h * (1.0 - g) * self.a_n
        self.acc_hat[:] = (am * self.a_n - af * self.acc_n) / (1.0 - af)
        self.q[:] = self.q_n + h * self.v_n if self.predictor == "velocity" else self.q_n

    def acceleration_of(self, q: np.ndarray) -> np.ndarray:
        """qdd_{n+1} for a given q_{n+1} (works on complex arrays too)."""
        return self.beta_p * (q - self.q_hat) + self.acc_hat

    def velocity_of(self, q: np.ndarray) -> np.ndarray:
        """qd_{n+1} for a given q_{n+1}."""
        return self.gamma_p * (q - self.q_hat) + self.v_hat

    def _next(self):
        p = self.params
        a1 = (self.q - self.q_hat) / (p.beta * self.h * self.h)
        acc1 = ((1.0 - p.alpha_m) * a1 + p.alpha_m * self.a_n - p.alpha_f * self.acc_n) / \
            (1.0 - p.alpha_f)
        return a1, acc1

    def local_error(self, tol: Tolerance) -> float:
        """Local truncation error estimate |(beta - 1/6) h^2 (qdd_{n+1} - qdd_n)|_inf of the
        step just solved (the estimator of [55] for Newmark-type schemes), weighted into
        metres, over ``tol.position``: <= 1 passes."""
        _, acc1 = self._next()
        d = self.weights * (acc1 - self.acc_n)
        if len(d) == 0:
            return 0.0
        return float(abs(self.params.beta - 1.0 / 6.0) * self.h**2 * np.abs(d).max()
                     / tol.position)

    def update(self) -> None:
        """Accept the step: q_n, qd_n, qdd_n, a_n <- values at t_{n+1}."""
        p = self.params
        a1, acc1 = self._next()
        v1 = self.v_hat + self.h * p.gamma * a1
        self.q_n[:] = self.q
        self.v_n[:] = v1
        self.v[:] = v1
        self.acc_n[:] = acc1
        self.a_n[:] = a1

    def restore(self) -> None:
        """Reject the step: q <- q_n."""
        self.q[:] = self.q_n

    def state(self) -> dict[str, np.ndarray]:
        """History of the last accepted step (checkpoint): q_n, qd_n, qdd_n, a_n of
        Eqs. (56-58) and the output velocity; q itself is the unknown (saved with it)."""
        return {"q_n": self.q_n, "v_n": self.v_n, "acc_n": self.acc_n, "a_n": self.a_n,
                "v": self.v, "h": np.array([self.h])}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`state` (the step's own arrays are rebuilt by ``prepare``; the
        last step h decides whether ``prepare`` shifts a_n to a new step)."""
        for key, arr in self.state().items():
            if key != "h":
                arr[:] = state[key]
        self.h = float(state["h"][0])


class GeneralizedAlpha(AlphaArrays):
    """Generalized-alpha state of one second-order field ``q`` (a Function, the unknown).

    ``acceleration`` and ``velocity`` are UFL expressions of q_{n+1} for the residual forms.
    """

    def __init__(self, q: fem.Function, params: AlphaParameters,
                 predictor: str = "velocity") -> None:
        V = q.function_space
        self.function = q
        self._functions: list[fem.Function] = []

        def new(_):
            f = fem.Function(V)
            self._functions.append(f)
            return f.x.array

        super().__init__(q.x.array, params, new, predictor)
        self.weights = dof_weights(V)
        fq_hat, fv_hat, facc_hat, fv = self._functions[4:8]
        fv.name = f"{q.name}_velocity"
        self.v_function = fv
        msh = V.mesh
        self._beta_c = fem.Constant(msh, 0.0)
        self._gamma_c = fem.Constant(msh, 0.0)
        self.acceleration = self._beta_c * (q - fq_hat) + facc_hat
        self.velocity = self._gamma_c * (q - fq_hat) + fv_hat

    def prepare(self, h: float) -> None:
        super().prepare(h)
        self._beta_c.value = self.beta_p
        self._gamma_c.value = self.gamma_p


class ThetaMethod:
    """Theta-method state of one first-order field ``p`` (Eqs. 66-68), with the two states
    before p_n for the local error estimate (module docstring)."""

    def __init__(self, p: fem.Function, theta: float = 0.5) -> None:
        if not 0.0 <= theta <= 1.0:
            raise ValueError(f"theta must lie in [0, 1], got {theta!r}")
        self.p = p
        self.theta = theta
        self.p_n = fem.Function(p.function_space)
        self.p_n.x.array[:] = p.x.array
        self._inv_h = fem.Constant(p.function_space.mesh, 0.0)
        self.h = 0.0
        n = len(p.x.array)
        self.weights = dof_weights(p.function_space)   # unit of the tolerance per entry
        self.position_weights: np.ndarray | None = None  # metres per unit, if known
        self.past = np.zeros((2, n))     # p_{n-1}, p_{n-2}
        self.past_h = np.zeros(2)        # t_n - t_{n-1}, t_{n-1} - t_{n-2}
        self.known = 0                   # how many of them the run has reached

    @property
    def rate(self):
        """(p_{n+1} - p_n) / h as a UFL expression."""
        return self._inv_h * (self.p - self.p_n)

    def prepare(self, h: float) -> None:
        """Step size h; predictor p_{n+1} = p_n."""
        if not h > 0.0:
            raise ValueError(f"time step must be positive, got {h!r}")
        self.h = h
        self._inv_h.value = 1.0 / h
        self.p.x.array[:] = self.p_n.x.array

    def local_error(self, tol: Tolerance) -> float:
        """Largest weighted truncation error of the step just solved, (1/2 - theta) h^2 p^(2)
        + (1/6 - theta/2) h^3 p^(3) by divided differences (module docstring), over the
        tolerance of its kind: <= 1 passes. 0 before the run has two past states."""
        if self.known < 2 or len(self.p.x.array) == 0:
            return 0.0
        h, (h1, h2) = self.h, self.past_h
        p, p0, (p1, p2) = self.p.x.array, self.p_n.x.array, self.past
        d10, d11, d12 = (p - p0) / h, (p0 - p1) / h1, (p1 - p2) / h2
        d20, d21 = (d10 - d11) / (h + h1), (d11 - d12) / (h1 + h2)
        d30 = (d20 - d21) / (h + h1 + h2)
        th = self.theta
        e = np.abs(2.0 * (0.5 - th) * h * h * d20) + np.abs((1.0 - 3.0 * th) * h**3 * d30)
        if tol.temperature is not None:
            return float(np.max(self.weights * e) / tol.temperature)
        if self.position_weights is None:
            raise ValueError("a temperature error tolerance is needed: this field has no "
                             "thermal strain to judge its error by")
        return float(np.max(self.position_weights * e) / tol.position)

    def update(self) -> None:
        """Accept the step: p_{n-2}, p_{n-1}, p_n <- p_{n-1}, p_n, p_{n+1}."""
        self.past[1] = self.past[0]
        self.past[0] = self.p_n.x.array
        self.past_h[1] = self.past_h[0]
        self.past_h[0] = self.h
        self.known = min(2, self.known + 1)
        self.p_n.x.array[:] = self.p.x.array

    def restore(self) -> None:
        """Reject the step."""
        self.p.x.array[:] = self.p_n.x.array

    def state(self) -> dict[str, np.ndarray]:
        """History of the last accepted steps (checkpoint): p_n of Eq. (66) and the two
        states before it with their steps (the error estimate)."""
        return {"p_n": self.p_n.x.array, "past": self.past, "past_h": self.past_h,
                "known": np.array([self.known])}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Inverse of :meth:`state`."""
        self.p_n.x.array[:] = state["p_n"]
        self.past[:] = state["past"]
        self.past_h[:] = state["past_h"]
        self.known = int(state["known"][0])
