# # Stability on hard cases (issue 6): a matrix of runs, each checked from its own outputs
#
# Every case runs in its own process (`--case NAME`), writes the output contract of
# the README's "What a run writes" (summary.json, probes.csv) into `OUT/NAME/`, and the parent reads those
# files back and decides PASS/FAIL with the measured numbers:
#
# | group | what | expected |
# | --- | --- | --- |
# | penalty | plate dropped (v0 = 5 cm/s) on a rigid plane under gravity, eps_N = 1e5 ... 1e9 N/m^3 | settles at the penetration rho h g / eps_N |
# | initial_penetration | plate starting 10 static depths inside the plane (eps_N = 1e6) | pushed out; rebound speed <= omega_N * depth; settles at rho h g / eps_N |
# | dt | cantilever strip free vibration, rho_inf = 1, dt = T/50, 10x, 100x | bounded, energy never grows |
# | rho_inf | same at dt = T/5, rho_inf = 0, 0.5, 0.8, 1 | energy decay = the generalized-alpha modal prediction, ordered in rho_inf |
# | long | coupled thermal cantilever (Sec. 6.2, RFTC, coarse), 1000 s | finishes, finite, early growth as Sec. 6.2, amplitude growth rate within the saturated thermal moment's bound (linear late) |
# | deploy | stowed 4-panel array, contact on, theta0 = 2 and 0.5 deg | no contact force at the start, runs |
# | eclipse | thermal cantilever with emission, sun switched off in one step | dT0/dt = -2 zeta sigma (T^4 - T_a^4)/(rho c h) after |
# | diverging | huge suddenly applied pressure, dt_min = dt/4 | stops with a clear reason, readable probes.csv |
#
# ```
# python scripts/checks/stability_matrix.py --quick          # coarse meshes, short times
# python scripts/checks/stability_matrix.py                  # full matrix (docs/stability.md)
# python scripts/checks/stability_matrix.py --only penalty   # cases whose name contains a word
# ```
#
# Outputs: OUT/matrix.csv (case, group, result, reason, numbers, wall_s) and the table on
# stdout; docs/stability.md discusses the results.
from __future__ import annotations

import argparse
import csv
import json
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
G = 9.81


@dataclass
class Case:
    """One row of the matrix: ``run(out, quick, **params)`` in a child process, then
    ``check(out, quick, **params)`` -> (passed, reason, numbers) in the parent."""

    name: str
    group: str
    run: Callable
    check: Callable
    params: dict = field(default_factory=dict)


# -- reading outputs back ------------------------------------------------------------------
class Outputs:
    """summary.json and probes.csv of one case (missing files are reported, not raised)."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.problems: list[str] = []
        self.summary: dict = {}
        self.data = None
        try:
            self.summary = json.loads((out / "summary.json").read_text())
        except (OSError, ValueError) as err:
            self.problems.append(f"summary.json unreadable ({type(err).__name__})")
        try:
            self.data = np.genfromtxt(out / "probes.csv", delimiter=",", names=True,
                                      deletechars="", ndmin=1)
        except (OSError, ValueError) as err:
            self.problems.append(f"probes.csv unreadable ({type(err).__name__})")

    @property
    def status(self) -> str:
        return str(self.summary.get("status", "no summary"))

    def col(self, name: str) -> np.ndarray:
        return np.asarray(self.data[name], dtype=float)

    def basic(self, expect_completed: bool = True) -> str | None:
        """None if the run completed (or stopped, when not expected to complete) with finite,
        consistent outputs; otherwise the first problem."""
        if self.problems:
            return "; ".join(self.problems)
        if expect_completed and self.status != "completed":
            return f"status: {self.status}"
        if self.data is None or self.data.size == 0:
            return "probes.csv has no rows"
        bad = [n for n in self.data.dtype.names if not np.all(np.isfinite(self.col(n)))]
        if bad:
            return f"non-finite values in probes.csv: {bad}"
        t = self.col("t")
        reached = self.summary.get("t_end_reached", self.summary.get("t_end", np.nan))
        if not np.isclose(t[-1], reached, rtol=1e-9, atol=1e-12):
            return f"last probe time {t[-1]:.6g} != time reached {reached}"
        if len(t) != self.summary.get("steps", -1) + 1:
            return f"{len(t)} probe rows for {self.summary.get('steps')} steps"
        return None

    def counters(self) -> dict:
        s = self.summary
        return {"steps": s.get("steps"), "rejected": s.get("rejected_steps"),
                "max_newton": s.get("max_newton_iterations")}


# -- 1, 7: a plate on a rigid plane ---------------------------------------------------------
PLATE = {"E": 7e10, "nu": 0.3, "rho": 2700.0, "h": 0.002, "side": 0.5, "mu": 50.0}
"""0.5 m aluminium sheet (rho h = 5.4 kg/m^2) as tests/contact_case.py, with mass-proportional
damping mu = 50 1/s: every mode decays as exp(-mu t/2), whatever eps_N (settles in 0.3 s)."""


def static_depth(eps: float) -> float:
    """Penetration at rest rho h g / eps_N: the penalty pressure carries the weight."""
    return PLATE["rho"] * PLATE["h"] * G / eps


def plate_on_plane(out: Path, quick: bool, eps: float, v0: float = 0.05,
                   depth0: float = 0.0, rho_inf: float = 0.5, dt: float | None = None,
                   t_end: float | None = None) -> None:
    """Plate released at a penetration ``depth0`` (m) moving down at v0 onto a fixed plane;
    dt = 2.5 ms (quick) or 1 ms and t_end = 0.25 s (quick) or 0.5 s unless given."""
    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    from forms.contact import ContactLaw
    from forms.plate import PlateMaterial
    from rftc_fem import compat
    from rftc_fem.assembly import MonolithicSystem
    from rftc_fem.contact import Contact, ContactPair, RigidSurface
    from rftc_fem.elements import hermite_interpolate
    from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
    from rftc_fem.joints import RigidBodyTerm
    from rftc_fem.plate import Plate, rectangle
    from rftc_fem.rigid import RigidBody
    from rftc_fem.runner import SceneOutput, Stepping, run_scene
    from rftc_fem.simulation import Simulation

    p = PLATE
    h, a = p["h"], p["side"]
    mat = PlateMaterial(E=p["E"], nu=p["nu"], rho=p["rho"], thickness=h, damping=p["mu"])
    body = RigidBody("ground", 1.0, [1.0, 1.0, 1.0])
    for k in range(6):
        body.prescribe(k, lambda t, v=body.q[k]: v)
    ground = RigidBodyTerm(body)
    plate = Plate(rectangle(MPI.COMM_WORLD, a, a, 2, 2), mat, name="plate",
                  initial=lambda X: ufl.as_vector([X[0], X[1], h / 2 - depth0]))
    contact = Contact([plate, RigidSurface.plane(ground)],
                      [ContactPair("plate", "ground", ContactLaw(eps, eps, 0.3, 0.3))])
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(rho_inf))
    v = fem.Function(plate.V)
    hermite_interpolate(v, plate.frame, lambda X: ufl.as_vector([0.0, 0.0, -v0]))
    alpha.set_initial(velocity=v.x.array.copy())
    F = plate.dynamic_residual(alpha.acceleration, alpha.velocity,
                               gravity=ufl.as_vector([0.0, 0.0, -G]))
    system = MonolithicSystem([plate.r], [F], [], global_terms=[ground, contact])
    area = a * a
    mean_w = compat.form((plate.r[2] - plate.R[2]) / area * plate.dx)
    mean_vz = compat.form(alpha.v_function[2] / area * plate.dx)
    sim = Simulation(system, [alpha, contact])

    def sample():
        s = contact.summary()
        values = {"mean_w": compat.assemble_scalar(mean_w),
                  "mean_vz": compat.assemble_scalar(mean_vz),
                  "penetration": max(0.0, -s["min_gap"]), "normal_force": s["normal_force"][2],
                  "active": s["active"]}
        return values if MPI.COMM_WORLD.rank == 0 else None

    t_end = t_end or (0.25 if quick else 0.5)
    dt = dt or (2.5e-3 if quick else 1e-3)
    output = SceneOutput(["mean_w", "mean_vz", "penetration", "normal_force", "active"], sample,
                         switches={"eps_n": eps, "v0": v0, "depth0": depth0, "rho_inf": rho_inf,
                                   "damping": p["mu"]})
    run_scene(f"stability/{out.name}", sim, output, out, Stepping(t_end, dt), system.size,
              progress=False)


def _settled(o: Outputs, eps: float) -> tuple[float, float]:
    """(mean penetration over the last 20 % of the run, its error against rho h g / eps)."""
    t, pen = o.col("t"), o.col("penetration")
    final = float(pen[t >= 0.8 * t[-1]].mean())
    return final, final / static_depth(eps) - 1.0


def check_penalty(out: Path, quick: bool, eps: float, **_) -> tuple[bool, str, dict]:
    o = Outputs(out)
    if (why := o.basic()):
        return False, why, o.counters()
    final, err = _settled(o, eps)
    nums = {"penetration": final, "rho_h_g_over_eps": static_depth(eps), "rel_error": err,
            "max_penetration": float(o.col("penetration").max()), **o.counters()}
    if abs(err) > 0.02:
        return False, f"settled penetration off by {err:+.1%}", nums
    return True, "settles at rho h g / eps_N", nums


def check_initial_penetration(out: Path, quick: bool, eps: float, depth0: float,
                              **_) -> tuple[bool, str, dict]:
    """Pushed out; the rebound speed cannot exceed the release of the penalty energy,
    v <= omega_N depth0 with omega_N = sqrt(eps/(rho h)) (gravity and damping only lower it)."""
    o = Outputs(out)
    if (why := o.basic()):
        return False, why, o.counters()
    final, err = _settled(o, eps)
    v_bound = np.sqrt(eps / (PLATE["rho"] * PLATE["h"])) * depth0
    v_up = float(o.col("mean_vz").max())
    nums = {"depth0": depth0, "penetration": final, "rel_error": err, "v_up_max": v_up,
            "v_bound": v_bound, "penetration_after_step1": float(o.col("penetration")[1]),
            **o.counters()}
    if not o.col("penetration")[1] < depth0:
        return False, "not pushed out in the first step", nums
    if v_up > 1.001 * v_bound:
        return False, "rebound faster than the penalty energy allows", nums
    if abs(err) > 0.02:
        return False, f"settled penetration off by {err:+.1%}", nums
    return True, "pushed out, energy-bounded rebound, settles", nums


# -- 2, 3: cantilever strip in free vibration -----------------------------------------------
def strip_period() -> float:
    """First period of the verification strip (L = 1, h = 0.01, E = 1e9, rho = 100)."""
    D = 1e9 * 0.01**3 / 12.0
    f = 1.8751040687**2 / (2.0 * np.pi) * np.sqrt(D / (100.0 * 0.01))
    return 1.0 / f


def run_script(script: str, *args: str) -> None:
    """``python scripts/<script>.py *args``, ``script`` relative to scripts/ (its output goes
    to this case's log)."""
    subprocess.run([sys.executable, str(ROOT / "scripts" / f"{script}.py"), *args], check=True)


def cantilever(out: Path, quick: bool, dt_factor: float, rho_inf: float) -> None:
    """scripts/checks/verification.py cantilever-vibration at dt = dt_factor * T/50."""
    run_script("checks/verification", "cantilever-vibration", "--out", str(out), "--no-progress",
               "--nx", "8" if quick else "16", "--dt", repr(dt_factor * strip_period() / 50.0),
               "--periods", "5" if quick else "10", "--rho-inf", repr(rho_inf))


def sdof_energy_ratio(rho_inf: float, omega_dt: float, steps: int) -> float:
    """E_N/E_0 of x'' + w^2 x = 0 under generalized-alpha (Eqs. 56-62), from x0 = 1, v0 = 0,
    a0 = -w^2 (w = 1): the amplification matrix built from the scheme's equations."""
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    gam = 0.5 + af - am
    beta = 0.25 * (gam + 0.5) ** 2
    h = omega_dt
    # unknowns (x, v, qdd, a)_{n+1}: x = x + h v + h^2 (1/2 - beta) a + h^2 beta a1,
    # v1 = v + h (1 - gam) a + h gam a1, qdd1 = -x1, (1 - am) a1 + am a = (1 - af) qdd1 + af qdd
    Lm = np.array([[1, 0, 0, -h * h * beta], [0, 1, 0, -h * gam], [1, 0, 1, 0],
                   [0, 0, -(1 - af), 1 - am]], dtype=float)
    Rm = np.array([[1, h, 0, h * h * (0.5 - beta)], [0, 1, 0, h * (1 - gam)], [0, 0, 0, 0],
                   [0, 0, af, -am]], dtype=float)
    A = np.linalg.solve(Lm, Rm)
    s = np.linalg.matrix_power(A, steps) @ np.array([1.0, 0.0, -1.0, -1.0])
    return float(s[0] ** 2 + s[1] ** 2)


BETA_L = (1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349)
"""Cantilever eigenvalues (cos b cosh b = -1). The tip-load static shape holds the share
(1/b_i^4)/(sum 1/b^4 = 1/12) of its energy in mode i: 97.07 %, 2.47 %, 0.32 %, 0.08 %."""


def modal_energy_ratio(rho_inf: float, omega1_dt: float, steps: int) -> float:
    """E_N/E_0 of the strip released from the tip-load shape: each beam mode's share times
    its SDOF ratio at omega_i dt = omega1 dt (b_i/b_1)^2."""
    b1 = BETA_L[0]
    return sum(12.0 / b**4 * sdof_energy_ratio(rho_inf, omega1_dt * (b / b1) ** 2, steps)
               for b in BETA_L)


def _vibration(o: Outputs, steps_per_period: int) -> dict:
    """Energy ratio, largest rise above E0, largest rise from one period to the next (after
    the first period), first-step overshoot, amplitude."""
    e, w = o.col("energy"), o.col("P.w")
    per = e[::steps_per_period]
    return {"energy_ratio": float(e[-1] / e[0]),
            "energy_max_rise": float((e.max() - e[0]) / e[0]),
            "period_to_period_rise": float(np.max(np.diff(per[1:]) / e[0], initial=0.0)),
            "first_step_E1_over_E0": float(e[1] / e[0]),
            "max_w_over_w0": float(np.abs(w).max() / abs(w[0]))}


def check_dt(out: Path, quick: bool, dt_factor: float, **_) -> tuple[bool, str, dict]:
    o = Outputs(out)
    if (why := o.basic()):
        return False, why, o.counters()
    nums = {"dt_over_T": dt_factor / 50.0, **_vibration(o, max(1, round(50 / dt_factor))),
            **o.counters()}
    # rho_inf = 1 is the trapezoidal rule: energy-conserving for a linear system; the
    # nonlinear strip (w/L = 1e-3, strain terms ~ (w/L)^2) leaves fluctuations ~1e-6
    if nums["energy_max_rise"] > 1e-5:
        return False, "energy grows", nums
    if nums["max_w_over_w0"] > 1.01:
        return False, "amplitude exceeds the initial deflection", nums
    return True, "bounded, energy conserved (rho_inf = 1)", nums


def check_rho(out: Path, quick: bool, dt_factor: float, rho_inf: float,
              **_) -> tuple[bool, str, dict]:
    """Energy after N steps against the modal generalized-alpha prediction; no growth from
    one period to the next. (The first steps may overshoot E0 for rho_inf < 1: the scheme's
    velocity overshoot of modes with omega dt >> 1, also in the SDOF model; docs/stability.md.)"""
    o = Outputs(out)
    if (why := o.basic()):
        return False, why, o.counters()
    nums = _vibration(o, max(1, round(50 / dt_factor)))
    steps = o.summary["steps"]
    pred = modal_energy_ratio(rho_inf, 2.0 * np.pi * dt_factor / 50.0, steps)
    nums.update({"modal_prediction": pred, **o.counters()})
    if nums["period_to_period_rise"] > 1e-5:
        return False, "energy grows from one period to the next", nums
    loss, pred_loss = 1.0 - nums["energy_ratio"], 1.0 - pred
    if abs(loss - pred_loss) > 0.01 * pred_loss + 1e-3:
        return False, "dissipation differs from the generalized-alpha modal value", nums
    return True, "dissipation as generalized-alpha predicts", nums


def check_rho_order(results: dict) -> tuple[bool, str, dict]:
    """Energy left after the run must decrease with rho_inf (more dissipation)."""
    ratios = {k: v[2].get("energy_ratio") for k, v in results.items() if k.startswith("rho_inf_")}
    if len(ratios) < 2 or any(r is None for r in ratios.values()):
        return False, "rho_inf cases missing", {}
    order = sorted(ratios, key=lambda k: float(k.split("_")[-1]))
    vals = [ratios[k] for k in order]
    ok = all(a < b for a, b in zip(vals, vals[1:]))
    return ok, "energy left increases with rho_inf" if ok else "not ordered", \
        {k: ratios[k] for k in order}


# -- 4: long coupled thermal vibration -----------------------------------------------------
def _long_args(quick: bool) -> list[str]:
    """scripts/cantilever_thermal.py arguments of the case: coupled flux, 4 x 2 mesh, 0.1 s."""
    return ["--flux", "coupled", "--nx", "4", "--ny", "2", "--dt", "0.1",
            "--t-end", "60" if quick else "1000", "--no-progress", "--write-every", "100000"]


def long_thermal(out: Path, quick: bool) -> None:
    """scripts/cantilever_thermal.py --flux coupled on the 4 x 2 mesh, dt = 0.1 s."""
    run_script("cantilever_thermal", *_long_args(quick), "--out", str(out))


def thermal_growth_bound(quick: bool) -> float:
    """Fastest growth (m/s) of the first-mode tip amplitude that the bounded thermal moment
    allows, omega_1 G. Mode 1 (phi(l) = 1): eta'' + omega^2 eta = omega^2 g(t) with
    g = c alpha T1 l^2 / 2 for a uniform T1 (the tip's static thermal bending alpha T1 l^2 / 2
    times its first-mode share c = 2 phi'(l) l^2 / (b^4 int phi^2) = 0.891), and
    |T1| <= T_sat = q_T / (2 kbar) (kbar h T1 = (h/2)(q+ - q-), Eq. 46, relaxes to the flux
    and |q+ - q-| <= q_T). With A^2 = eta^2 + eta'^2 / omega^2, dA/dt = eta' g / A <= omega G,
    G = c alpha T_sat l^2 / 2: once T1 is saturated the linear model's amplitude can grow
    linearly at most, whatever the phase lag (the plate of Sec. 6, the coupled flux)."""
    from rftc_fem.tables import SEC6_PLATE as a, SEC62_FLUX
    b = BETA_L[0]
    sigma = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    x = np.linspace(0.0, 1.0, 4001)
    phi = np.cosh(b * x) - np.cos(b * x) - sigma * (np.sinh(b * x) - np.sin(b * x))
    dphi_l = b * (np.sinh(b) + np.sin(b) - sigma * (np.cosh(b) - np.cos(b)))  # l phi'(l)
    c = 2.0 * (dphi_l / phi[-1]) / (b**4 * np.trapz((phi / phi[-1]) ** 2, x))
    D = a["E"] * a["thickness"]**3 / (12.0 * (1.0 - a["nu"]**2))
    omega = b**2 / a["length"]**2 * np.sqrt(D / (a["rho"] * a["thickness"]))
    t_sat = SEC62_FLUX["coupled"]["q_t"] / (2.0 * a["conductivity"])
    return float(omega * c * a["alpha"] * t_sat * a["length"]**2 / 2.0)


def check_long(out: Path, quick: bool, **_) -> tuple[bool, str, dict]:
    """Growth rate of the first 60 s against the 30 s run of docs/thermal.md (+0.026 1/s at
    dt = 0.02 s; at 0.1 s the integrator damps somewhat more). The linear model has nothing
    that limits the flutter, so the amplitude is not bounded; what is bounded is its growth
    rate once T1 saturates (``thermal_growth_bound``). Full mode: the growth no longer
    accelerates in the last 200 s (at most linear, no exponential runaway)."""
    from rftc_fem.analysis import amplitude_growth
    o = Outputs(out)
    if (why := o.basic()):
        return False, why, o.counters()
    t, w = o.col("t"), o.col("P.w")
    early = t <= 60.0
    rate, _, _, period = amplitude_growth(t[early], w[early], skip=1.5)
    _, amp, ta, _ = amplitude_growth(t, w, skip=1.5)
    window = 20.0   # linear fits of the cycle amplitudes over 20 s windows
    slopes = [np.polyfit(ta[(ta >= s0) & (ta < s0 + window)],
                         amp[(ta >= s0) & (ta < s0 + window)], 1)[0]
              for s0 in np.arange(ta[0], ta[-1] - window, window)]
    bound = thermal_growth_bound(quick)
    nums = {"t_end": float(t[-1]), "growth_0_60s": rate, "period": period,
            "max_abs_w": float(np.abs(w).max()), "max_amplitude_rate": float(max(slopes)),
            "amplitude_rate_bound": bound, **o.counters()}
    if not 0.5 * 0.026 < rate < 2.0 * 0.026:
        return False, "early growth rate inconsistent with Sec. 6.2", nums
    if nums["max_amplitude_rate"] > bound:
        return False, "amplitude grows faster than the bounded thermal moment allows", nums
    if t[-1] > 500.0:   # full mode: the last 200 s against the 200 s before
        late = [np.polyfit(ta[m], amp[m], 1)[0] for m in
                ((ta >= t[-1] - 400.0) & (ta < t[-1] - 200.0), ta >= t[-1] - 200.0)]
        nums["amplitude_rate_late"] = late
        if late[1] > 1.5 * late[0]:   # exceeded by any exponential growth >= 0.002 1/s
            return False, "late growth accelerates (not the saturated, linear regime)", nums
    return True, "finishes, finite, growth consistent, growth rate within the thermal bound", nums


# -- 5: stowed array with contact ----------------------------------------------------------
def deploy(out: Path, quick: bool, theta0: float) -> None:
    """rftc_fem.deployment scene (2 x 2 cells per panel, no heat) with contact on."""
    from mpi4py import MPI

    from rftc_fem import options
    from rftc_fem.deployment import ArrayGeometry, ContactSettings, deployment
    from rftc_fem.runner import SceneOutput, Stepping, run_scene

    p = argparse.ArgumentParser()
    options.add_satellite_arguments(p)
    table1 = p.parse_args([])
    plate_mat = options.plate_material(table1)
    geo = ArrayGeometry(length=5.0, width=1.0, n_panels=4, theta0=np.deg2rad(theta0))
    scene = deployment(MPI.COMM_WORLD, plate_mat, None, geo, ContactSettings(), nx=2, ny=2,
                       shadowing=False)
    contact = scene.terms[-1]

    def sample():
        row = scene.sample()
        s = contact.summary()
        extra = {"contact.normal": float(np.linalg.norm(s["normal_force"])),
                 "contact.active": s["active"], "contact.penetration": max(0.0, -s["min_gap"])}
        return None if row is None else {**row, **extra}

    output = SceneOutput([*scene.probe_names, "contact.normal", "contact.active",
                          "contact.penetration"], sample, switches=scene.switches)
    t_end, dt = (1.0, 0.1) if quick else (5.0, 0.05)
    run_scene(f"stability/{out.name}", scene.simulation, output, out, Stepping(t_end, dt),
              scene.dofs, progress=False)


def check_deploy(out: Path, quick: bool, theta0: float, **_) -> tuple[bool, str, dict]:
    o = Outputs(out)
    if (why := o.basic()):
        return False, why, o.counters()
    fn, act = o.col("contact.normal"), o.col("contact.active")
    nums = {"contact_force_step1": float(fn[1]), "active_step1": int(act[1]),
            "max_contact_force": float(fn.max()), "max_active": int(act.max()),
            "max_penetration": float(o.col("contact.penetration").max()),
            "max_hinge_residual": float(np.abs(o.col("hinge.residual")).max()), **o.counters()}
    if act[1] > 0:
        return False, "spurious contact at the stowed start", nums
    return True, "no spurious contact, runs", nums


# -- 6: eclipse entry ----------------------------------------------------------------------
ECLIPSE = {"zeta": 0.5, "T_r": 290.0, "T_a": 3.0, "t_s": 4.0}


def eclipse(out: Path, quick: bool) -> None:
    """Constant-flux thermal cantilever (Sec. 6.2, linear) with emission on both faces; the
    sun (q_T = 1067 W/m^2) is switched off at t_s: S(t) = q_T for t < t_s, 0 after."""
    from mpi4py import MPI

    from rftc_fem.options import add_plate_arguments, build_plate, thermal_material
    from rftc_fem.probes import PlateProbes
    from rftc_fem.runner import SceneOutput, Stepping, run_scene
    from rftc_fem.tables import SEC62_FLUX
    from rftc_fem.thermal import Sun, ThermalPlate
    from rftc_fem.thermal_scene import thermal_simulation

    e = ECLIPSE
    t_end, dt = e["t_s"] + (4.0 if quick else 16.0), 0.02
    q_t = SEC62_FLUX["constant"]["q_t"]
    p = argparse.ArgumentParser()
    add_plate_arguments(p, nx=4, ny=2)
    args = p.parse_args(["--model", "linear", "--emissivity-top", str(e["zeta"]),
                         "--emissivity-bottom", str(e["zeta"]),
                         "--reference-temperature", str(e["T_r"]),
                         "--ambient-temperature", str(e["T_a"])])
    plate = build_plate(MPI.COMM_WORLD, args)
    thermal = ThermalPlate(plate, thermal_material(args), model="rfct", sun=Sun(q_t),
                           ambient_temperature=args.ambient_temperature)
    clamp = plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))
    sim, _, dofs = thermal_simulation(plate, thermal, [clamp], rho_inf=args.rho_inf)

    def sun_switch(t: float) -> None:
        thermal.solar_flux.value = q_t if t < e["t_s"] - 1e-9 else 0.0

    sim.before_step.append(sun_switch)
    probes = PlateProbes(plate.mesh, {"P": (args.length, args.width)},
                         {**thermal.quantities(), "w": plate.r[2] - plate.R[2]})
    output = SceneOutput(probes.names, probes.sample, switches={**e, "q_t": q_t})
    run_scene(f"stability/{out.name}", sim, output, out, Stepping(t_end, dt), dofs,
              progress=False)


def check_eclipse(out: Path, quick: bool, **_) -> tuple[bool, str, dict]:
    """T0 is uniform (uniform flux, no in-plane gradient): rho c h dT0/dt = q^+ + q^-. In the
    first step after t_s: radiation only, -2 zeta sigma (T^4 - T_a^4) at T = T_r + T0(t_s)."""
    from forms.heat import STEFAN_BOLTZMANN
    from rftc_fem.tables import SEC6_PLATE as pp
    o = Outputs(out)
    if (why := o.basic()):
        return False, why, o.counters()
    e = ECLIPSE
    t, T0, w = o.col("t"), o.col("P.T0"), o.col("P.w")
    rch = pp["rho"] * pp["specific_heat"] * pp["thickness"]
    s = int(np.argmin(np.abs(t - e["t_s"])))
    rate_after = (T0[s + 1] - T0[s]) / (t[s + 1] - t[s])
    rate_before = (T0[s - 1] - T0[s - 2]) / (t[s - 1] - t[s - 2])
    T = e["T_r"] + T0[s]
    ref = -2.0 * e["zeta"] * STEFAN_BOLTZMANN * (T**4 - e["T_a"] ** 4) / rch
    T1_before = o.col("P.T1")[s - 1]
    w_thermal = 2.3e-5 * T1_before * pp["length"] ** 2 / 2.0  # |alpha T1 l^2 / 2|
    nums = {"dT0dt_before": rate_before, "dT0dt_after": rate_after, "radiation_only": ref,
            "rel_error": rate_after / ref - 1.0, "T1_before": T1_before,
            "T1_end": float(o.col("P.T1")[-1]), "max_abs_w_after": float(np.abs(w[s:]).max()),
            "thermal_bending": w_thermal, **o.counters()}
    if abs(nums["rel_error"]) > 0.01:
        return False, "T0 rate after the switch is not radiation only", nums
    if nums["max_abs_w_after"] > 3.0 * abs(w_thermal):
        return False, "vibration after the switch unbounded", nums
    return True, "radiation-only cooling after the switch, bounded vibration", nums


# -- 8: a case that cannot go on -----------------------------------------------------------
def diverging(out: Path, quick: bool) -> None:
    """Verification strip with a 1e8 Pa pressure applied at once; dt = 0.01 s, dt_min = dt/4."""
    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    from forms.plate import PlateMaterial
    from rftc_fem.assembly import MonolithicSystem
    from rftc_fem.integrators import AlphaParameters, GeneralizedAlpha
    from rftc_fem.plate import Plate, rectangle
    from rftc_fem.probes import PlateProbes
    from rftc_fem.runner import SceneOutput, Stepping, run_scene
    from rftc_fem.simulation import Simulation

    plate = Plate(rectangle(MPI.COMM_WORLD, 1.0, 0.1, 8, 1),
                  PlateMaterial(E=1e9, nu=0.0, rho=100.0, thickness=0.01))
    bcs = [plate.fix(plate.vertices_where(lambda x: np.isclose(x[0], 0.0)))]
    alpha = GeneralizedAlpha(plate.r, AlphaParameters(0.8))
    q = fem.Constant(plate.mesh, 1e8)
    F = plate.dynamic_residual(alpha.acceleration, alpha.velocity) \
        - q * ufl.TestFunction(plate.V)[2] * plate.dx
    system = MonolithicSystem([plate.r], [F], bcs)
    probes = PlateProbes(plate.mesh, {"P": (1.0, 0.05)}, {"w": plate.r[2] - plate.R[2]})
    dt = 0.01
    run_scene(f"stability/{out.name}", Simulation(system, [alpha]),
              SceneOutput(probes.names, probes.sample, switches={"pressure": 1e8}), out,
              Stepping(0.1, dt, dt_min=dt / 4), system.size, progress=False)


def check_diverging(out: Path, quick: bool, **_) -> tuple[bool, str, dict]:
    o = Outputs(out)
    if (why := o.basic(expect_completed=False)):
        return False, why, o.counters()
    nums = {"status": o.status, "probe_rows": int(o.data.size), **o.counters()}
    if not o.status.startswith("stopped: Newton did not converge"):
        return False, f"expected a Newton stop, got '{o.status}'", nums
    return True, "stops with the reason in summary.json, probes.csv readable", nums


# -- the matrix -----------------------------------------------------------------------------
CASES = [
    *[Case(f"penalty_{e:.0e}", "penalty", plate_on_plane, check_penalty, {"eps": e})
      for e in (1e5, 1e6, 1e7, 1e8, 1e9)],
    Case("initial_penetration", "initial_penetration", plate_on_plane,
         check_initial_penetration, {"eps": 1e6, "v0": 0.0, "depth0": 10 * static_depth(1e6)}),
    *[Case(f"dt_{k}x", "dt", cantilever, check_dt, {"dt_factor": k, "rho_inf": 1.0})
      for k in (1, 10, 100)],
    *[Case(f"rho_inf_{r:g}", "rho_inf", cantilever, check_rho, {"dt_factor": 10, "rho_inf": r})
      for r in (0.0, 0.5, 0.8, 1.0)],
    Case("long_thermal", "long", long_thermal, check_long),
    *[Case(f"deploy_{a:g}deg", "deploy", deploy, check_deploy, {"theta0": a}) for a in (2.0, 0.5)],
    Case("eclipse", "eclipse", eclipse, check_eclipse),
    Case("diverging", "diverging", diverging, check_diverging),
]


def _format(nums: dict) -> str:
    def f(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    return "; ".join(f"{k}={f(v)}" for k, v in nums.items())


def run_matrix(out: Path, quick: bool, only: str | None, timeout: float,
               check_only: bool = False) -> list[dict]:
    """Run every selected case in a child process (``check_only``: reuse the outputs already
    in ``out``), check its outputs, write matrix.csv."""
    from rftc_fem.script_runs import child_env   # the driver itself loads no DOLFINx

    out.mkdir(parents=True, exist_ok=True)
    env = child_env()
    rows, results = [], {}
    for case in CASES:
        if only and only not in case.name:
            continue
        d, log_path = out / case.name, out / f"{case.name}.log"
        start = time.perf_counter()
        rc = 0
        if not check_only:
            shutil.rmtree(d, ignore_errors=True)  # a case's directory holds only its run
            d.mkdir(parents=True)
            cmd = [sys.executable, str(Path(__file__).resolve()), "--case", case.name, "--out",
                   str(d)] + (["--quick"] if quick else [])
            with open(log_path, "w") as log:
                try:
                    rc = subprocess.run(cmd, cwd=ROOT, env=env, stdout=log, stderr=log,
                                        timeout=timeout).returncode
                except subprocess.TimeoutExpired:
                    rc = "timeout"
        wall = time.perf_counter() - start if not check_only else \
            Outputs(d).summary.get("wall_time_s", float("nan"))
        if rc == 0:
            passed, reason, nums = case.check(d, quick, **case.params)
        else:
            tail = log_path.read_text().strip().splitlines()[-1:] or [""]
            passed, reason, nums = False, f"process exit {rc}: {tail[0][:200]}", {}
            if (d / "summary.json").exists():
                nums = {"status": Outputs(d).status}
        results[case.name] = (passed, reason, nums)
        rows.append({"case": case.name, "group": case.group,
                     "result": "PASS" if passed else "FAIL", "reason": reason,
                     "numbers": _format(nums), "wall_s": f"{wall:.1f}"})
        print(f"{case.name:22s} {rows[-1]['result']:4s} {wall:7.1f} s  {reason}", flush=True)
    if any(r["group"] == "rho_inf" for r in rows):
        passed, reason, nums = check_rho_order(results)
        rows.append({"case": "rho_inf_order", "group": "rho_inf",
                     "result": "PASS" if passed else "FAIL", "reason": reason,
                     "numbers": _format(nums), "wall_s": "0.0"})
    with open(out / "matrix.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["case"])
        w.writeheader()
        w.writerows(rows)
    return rows


def print_table(rows: list[dict]) -> None:
    """The matrix as a Markdown table (as in docs/stability.md)."""
    print("\n| case | result | reason | numbers | wall (s) |\n| --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['case']} | {r['result']} | {r['reason']} | {r['numbers']} | {r['wall_s']} |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Stability matrix of hard cases (issue 6)",
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "results" / "stability_matrix")
    p.add_argument("--quick", action="store_true", help="coarse meshes, short times")
    p.add_argument("--only", help="run the cases whose name contains this")
    p.add_argument("--timeout", type=float, default=None,
                   help="seconds per case (default 1200 quick, 3600 full)")
    p.add_argument("--check-only", action="store_true",
                   help="re-check the outputs already in --out without running")
    p.add_argument("--case", help=argparse.SUPPRESS)  # child: run one case
    args = p.parse_args(argv)
    if args.case:
        case = {c.name: c for c in CASES}[args.case]
        case.run(args.out, args.quick, **case.params)
        return 0
    start = time.perf_counter()
    rows = run_matrix(args.out, args.quick, args.only,
                      args.timeout or (1200.0 if args.quick else 3600.0), args.check_only)
    print_table(rows)
    failed = sum(r["result"] == "FAIL" for r in rows)
    print(f"\n{len(rows) - failed}/{len(rows)} PASS in {time.perf_counter() - start:.0f} s; "
          f"{args.out / 'matrix.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
