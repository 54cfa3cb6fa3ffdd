# # The paper, regenerated: every example of Secs. 6-7, its figures overlaid, its claims checked
#
# One command runs every example of the paper's Secs. 6-7 at the durations its figures show,
# draws one figure per paper figure with the models overlaid as the paper shows them, and
# checks each statement of Secs. 6-7 from the outputs, writing a verdict with an error bar:
#
# ```
# make paper            # full length; results/paper/, docs/paper.md
# make paper-quick      # the same pipeline on each script's --quick run (CI)
# python scripts/paper.py --only sec61 sec62 --jobs 2
# mpirun -n 4 python scripts/paper.py      # one worker per rank
# ```
#
# Runs are independent processes, one serial run per core: the scenes have 650-1200 unknowns,
# far too few to gain from several ranks per run, so the cores are used by running scenes side
# by side. On one machine `--jobs N` (default: the number of cores) runs N at a time from a
# queue, longest first (a core that is free takes the next run); under `mpirun -n N` the
# communicator is split into N groups of one rank, and each rank runs its share of the runs
# (assigned longest first to the least loaded rank by each run's expected cost, the same
# assignment on every rank, no messages), then rank 0 draws the figures and checks the
# claims. A run is reused when its command, the library's and its script's code (their syntax
# trees: an edit of comments or docstrings alone does not count) and the DOLFINx version are
# unchanged (`OUT/runs/NAME/paper_key.txt`) and it completed.
#
# Claims are rows: the paper's words, where it says them, the quantity that tests it, computed
# from the probe histories (rftc_fem/analysis.py: growth rates with their fit error, cycle
# amplitudes and means, crossing times), and the verdict: "reproduced", "not reproduced"
# (with the reason found) or "not testable" (the paper gives nothing to compare with, e.g.
# its ABAQUS curves, or our runs' error bar is larger than the difference tested).
from __future__ import annotations

import ast
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from mpi4py import MPI

from forms.heat import STEFAN_BOLTZMANN
from rftc_fem import cli
from rftc_fem.analysis import Measure, cycles, first_time, growth_rate, \
    high_frequency_fraction, lag_correlation, mean, minimum, peak, spread, window
from rftc_fem.io import read_probes
from rftc_fem.rigid import CardanFrame
from rftc_fem.script_runs import child_env
from rftc_fem.spacecraft import maneuver_angle
from rftc_fem.tables import TABLE1
from rftc_fem.thermal import Sun

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Run:
    """One scene run: ``python scripts/<script>.py *args`` (+ ``--quick *quick``), ``script``
    relative to scripts/."""

    script: str
    args: tuple[str, ...] = ()
    quick: tuple[str, ...] = ()
    cost: float = 1.0            # relative wall time, for the longest-first schedule
    env: tuple[tuple[str, str], ...] = ()   # environment variables of the run


@dataclass(frozen=True)
class Curve:
    run: str
    column: str
    label: str
    style: str = "-"


@dataclass(frozen=True)
class Figure:
    """A paper figure: panels of overlaid probe curves (``phase``: w against dw/dt)."""

    name: str
    title: str
    panels: tuple[tuple[str, tuple[Curve, ...]], ...] = ()
    pictures: tuple[tuple[str, float], ...] = ()       # (run, time) pictures of the runs
    phase: bool = False


@dataclass(frozen=True)
class Outcome:
    measure: str
    verdict: str                 # reproduced | not reproduced | not testable
    detail: str = ""


@dataclass(frozen=True)
class Claim:
    """A statement of the paper and how it is tested from the runs."""

    id: str
    where: str
    words: str
    quantity: str
    evaluate: Callable[["Histories"], Outcome]
    reason: str = ""             # for a "not": what was found, and the run that shows it


RUNS: dict[str, Run] = {}
FIGURES: list[Figure] = []
CLAIMS: list[Claim] = []
QUICK = False                    # set by main(): claims use the quick runs' durations


def verdict(shown: bool) -> str:
    """reproduced if the claim is shown beyond the error bar, else not reproduced."""
    return "reproduced" if shown else "not reproduced"


# ## Sec. 6.1: a plate clamped at two sides (Figs. 7-8)
RUNS["s61_linear"] = Run("clamped_plate_thermal", ("--model", "linear"), cost=2)
RUNS["s61_nonlinear"] = Run("clamped_plate_thermal", ("--model", "nonlinear"), cost=2)
FIGURES.append(Figure("fig07_temperature", "Fig. 7: T0 and T1 at P (plate clamped at two sides)", (
    ("T0 at P (K)", (Curve("s61_nonlinear", "P.T0", "rftc-fem"),)),
    ("T1 at P (K/m)", (Curve("s61_nonlinear", "P.T1", "rftc-fem"),)))))
FIGURES.append(Figure("fig08_deflection", "Fig. 8: w at P, linear vs nonlinear model", (
    ("w at P (m)", (Curve("s61_linear", "P.w", "linear"),
                    Curve("s61_nonlinear", "P.w", "nonlinear", "--"))),)))


def _t0_rate(h: "Histories") -> Outcome:
    d = h["s61_nonlinear"]
    rate = np.polyfit(d["t"], d["P.T0"], 1)[0]
    exact = 1067.0 / (36.8 * 921.0 * 0.01)           # q_T / (rho c h), insulated edges, no emission
    rel = abs(rate / exact - 1)
    return Outcome(f"dT0/dt = {rate:.5g} K/s vs q_T/(rho c h) = {exact:.5g} (rel. {rel:.1e})",
                   verdict(rel < 1e-3))


CLAIMS.append(Claim(
    "6.1-a", "Sec. 6.1, Fig. 7", "the temperature field can be calculated precisely by the "
    "proposed method (T0 and T1 of P agree with ABAQUS)",
    "dT0/dt at P against its closed form q_T/(rho c h) (no emission, no edge flux: uniform "
    "T0); the ABAQUS curves are not in the paper's text", _t0_rate))


def _softening(h: "Histories") -> Outcome:
    lin, nl = peak(*h.xy("s61_linear", "P.w")), peak(*h.xy("s61_nonlinear", "P.w"))
    ratio = nl.value / lin.value if lin.value > 0 else float("inf")
    return Outcome(f"max|w| nonlinear {nl} m, linear {lin} m: ratio {ratio:.3g}",
                   verdict(ratio > 10.0))


CLAIMS.append(Claim(
    "6.1-b", "Sec. 6.1, Fig. 8", "for the nonlinear model, the thermal force causes the "
    "softening of the plate, which induces large transverse deformations; the linear model's "
    "transverse deformation is small", "max |w_P| nonlinear / linear over the run (> 10)",
    _softening))

# ## Sec. 6.2: a cantilevered plate (Figs. 10-11)
RUNS["s62_constant_linear"] = Run("cantilever_thermal", ("--flux", "constant", "--model", "linear"))
RUNS["s62_constant_nonlinear"] = Run("cantilever_thermal", ("--flux", "constant", "--model",
                                                           "nonlinear"))
RUNS["s62_coupled"] = Run("cantilever_thermal", ("--flux", "coupled", "--model", "linear"))
RUNS["s62_coupled_literal"] = Run("cantilever_thermal", ("--flux", "coupled", "--model", "linear",
                                                        "--heat-variant", "literal"))
FIGURES.append(Figure("fig10_linear_nonlinear", "Fig. 10: cantilever, constant flux: T1 and w at P", (
    ("T1 at P (K/m)", (Curve("s62_constant_linear", "P.T1", "linear"),
                       Curve("s62_constant_nonlinear", "P.T1", "nonlinear", "--"))),
    ("w at P (m)", (Curve("s62_constant_linear", "P.w", "linear"),
                    Curve("s62_constant_nonlinear", "P.w", "nonlinear", "--"))))))
FIGURES.append(Figure("fig11_coupled_constant", "Fig. 11: coupled vs constant heat flux", (
    ("T1 at P (K/m)", (Curve("s62_constant_linear", "P.T1", "constant flux"),
                       Curve("s62_coupled", "P.T1", "coupled (Galerkin T1)"),
                       Curve("s62_coupled_literal", "P.T1", "coupled (Eq. 47 literally)", ":"))),
    ("w at P (m)", (Curve("s62_constant_linear", "P.w", "constant flux"),
                    Curve("s62_coupled", "P.w", "coupled (Galerkin T1)"),
                    Curve("s62_coupled_literal", "P.w", "coupled (Eq. 47 literally)", ":"))))))


RUNS["s62_root_buckling"] = Run("root_buckling")


def _linear_vs_nonlinear(h: "Histories") -> Outcome:
    t, wl = h.xy("s62_constant_linear", "P.w")
    tn, wn = h.xy("s62_constant_nonlinear", "P.w")
    n = min(len(t), len(tn))
    diff = float(np.max(np.abs(wl[:n] - wn[:n])))
    scale = float(np.max(np.abs(wl[:n])))
    rel = diff / scale if scale > 0 else float("inf")
    detail = ""
    cl, cn = cycles(t, wl, 1.5), cycles(tn, wn, 1.5)
    if cl is not None and cn is not None and "s62_root_buckling" in h:
        T_cr = h.summary("s62_root_buckling")["T_cr_K"]
        k = min(len(cl.means), len(cn.means))
        parted = np.flatnonzero(np.abs(cn.means[:k] / cl.means[:k] - 1.0) > 0.1)
        if len(parted):
            t_p = float(cn.times[parted[0]])
            T0 = float(np.interp(t_p, tn, h["s62_constant_nonlinear"]["P.T0"]))
            detail = (f"the cycle means part by 10 % at t = {t_p:.3g} s, T0 = {T0:.3g} K = "
                      f"{T0 / T_cr:.2f} T_cr (root buckling temperature T_cr = {T_cr:.3g} K)")
    return Outcome(f"max|w_lin - w_nl| / max|w_lin| = {rel:.3g}", verdict(rel < 0.05), detail)


CLAIMS.append(Claim(
    "6.2-a", "Sec. 6.2, Fig. 10b", "the results of the linear and nonlinear models coincide "
    "well; for a cantilevered plate the linear model is accurate",
    "max |w_lin - w_nl| over the run relative to max |w_lin| (< 5 %)", _linear_vs_nonlinear,
    reason="the clamped root holds the plate's lateral thermal expansion, and with no "
           "emission T0 grows by q+/(rho c h) = 3.15 K/s without bound: the root is squeezed "
           "along y by E alpha T0/(1 - nu), which softens the nonlinear plate (Eq. 6) in "
           "bending, not the linear one. scripts/root_buckling.py computes the temperature at "
           "which the root buckles (linear buckling of the nonlinear plate about its flat "
           "pre-buckling state); the nonlinear deflection drifts from the linear one as T0 "
           "approaches it (the detail gives the fraction of T_cr at which they part)"))


def _growth(run: str, column: str, positive: bool, t0: float | None = None,
            refined: tuple[str, ...] = ()):
    """Claim on the growth rate of a vibration after t0: > 0 beyond two errors (positive),
    or 0 within two errors + 1e-4 1/s; the error adds the spread over ``refined`` runs."""
    def evaluate(h: "Histories") -> Outcome:
        g = h.over(run, refined, lambda r: h.growth(r, column, t0))
        bars = f" (fit error and the spread over {', '.join(refined)})" if refined else ""
        text = f"growth of the {column} amplitude {g} 1/s{bars}"
        if positive:
            return Outcome(text, verdict(g.exceeds(0.0)))
        return Outcome(text, verdict(bool(np.isfinite(g.value)
                                          and abs(g.value) <= 2 * g.error + 1e-4)))
    return evaluate


CLAIMS.append(Claim(
    "6.2-b", "Sec. 6.2, Fig. 11", "the constant heat-flux model cannot reveal the thermally "
    "induced vibration: the vibration amplitude of the deflection is constant",
    "growth rate of the w_P cycle amplitudes (|rate| within 2 errors + 1e-4 1/s)",
    _growth("s62_constant_linear", "P.w", False, 1.5)))
CLAIMS.append(Claim(
    "6.2-c", "Sec. 6.2, Fig. 11", "with the thermal-structural coupling model the vibration "
    "amplitudes of the temperature gradient and the deflection keep increasing",
    "growth rate of the w_P cycle amplitudes (> 2 errors above 0)",
    _growth("s62_coupled", "P.w", True, 1.5)))
CLAIMS.append(Claim(
    "6.2-c'", "Sec. 6.2, Fig. 11, Eq. (47) literally", "the same, with the paper's own "
    "through-thickness model (b1 = 0: T1 algebraic, no lag)",
    "growth rate of the w_P cycle amplitudes, literal Eq. (47)",
    _growth("s62_coupled_literal", "P.w", True, 1.5),
    reason="with b1 = 0 (Eq. 47 read literally) the T1 equation has no capacity: T1 "
           "follows the incidence at once, the thermal moment is in phase with the deflection "
           "(a change of stiffness that does no work over a cycle) and the amplitude does not "
           "grow. The Galerkin T1 (docs/design.md, section 4) lags the motion by "
           "rho c h^2/(12 kbar) = 0.19 s, and the lagged part of the moment does positive "
           "work. Shown by the runs of this row and of the Galerkin row above (full 30 s "
           "runs: -6.0e-4 +- 5e-5 1/s literal, +0.0263 +- 3e-6 1/s Galerkin)"))

# ## Sec. 7.1.1: a satellite and array in sunlight (Figs. 13-14)
T711 = ("--t-end", "100")
RUNS["s711_rftc"] = Run("satellite_array", ("--model", "rftc", *T711), cost=6)
RUNS["s711_rfct"] = Run("satellite_array", ("--model", "rfct", *T711), cost=6)
RUNS["s711_rftc_hub_shadow"] = Run("satellite_array", ("--model", "rftc", "--shadow", "on", *T711),
                                   cost=7)
RUNS["s711_rftc_nx32"] = Run("satellite_array", ("--model", "rftc", "--nx", "32", *T711),
                             ("--nx", "16"), cost=12)
RUNS["s711_rftc_dt"] = Run("satellite_array", ("--model", "rftc", "--dt", "0.025", *T711),
                           ("--dt", "0.025"), cost=12)
REFINED_711 = ("s711_rftc_nx32", "s711_rftc_dt")   # error bars of the Sec. 7.1.1 numbers
FIGURES.append(Figure("fig13_rftc_rfct", "Fig. 13: w and T1 at P, RFTC vs RFCT", (
    ("w at P (m)", (Curve("s711_rftc", "P.w", "RFTC"), Curve("s711_rfct", "P.w", "RFCT", "--"),
                    Curve("s711_rftc_hub_shadow", "P.w", "RFTC, hub's shadow on the array", ":"))),
    ("T1 at P (K/m)", (Curve("s711_rftc", "P.T1", "RFTC"),
                       Curve("s711_rfct", "P.T1", "RFCT", "--"),
                       Curve("s711_rftc_hub_shadow", "P.T1", "RFTC, hub's shadow", ":"))))))
FIGURES.append(Figure("fig14_hub", "Fig. 14: hub v_z and omega_y, RFTC vs RFCT", (
    ("v_z (m/s)", (Curve("s711_rftc", "hub.vz", "RFTC"), Curve("s711_rfct", "hub.vz", "RFCT", "--"))),
    ("omega_y (rad/s)", (Curve("s711_rftc", "hub.wy", "RFTC"),
                         Curve("s711_rfct", "hub.wy", "RFCT", "--"))))))


CLAIMS.append(Claim(
    "7.1.1-a", "Sec. 7.1.1, Fig. 13", "the RFCT model cannot reveal the thermally induced "
    "vibration: the vibration amplitude of the deflection is constant",
    "growth rate of the w_P cycle amplitudes, RFCT", _growth("s711_rfct", "P.w", False, 5.0)))
CLAIMS.append(Claim(
    "7.1.1-b", "Sec. 7.1.1, Fig. 13", "the vibration amplitudes of the deflection and the "
    "temperature gradient obtained by the RFTC model keep increasing",
    "growth rate of the w_P cycle amplitudes, RFTC, with the spread over a 2x finer mesh and "
    "a 2x smaller step", _growth("s711_rftc", "P.w", True, 5.0, REFINED_711)))
CLAIMS.append(Claim(
    "7.1.1-b'", "Sec. 7.1.1, Fig. 13, Eq. (47) literally", "the same, with the paper's own "
    "through-thickness model (b1 = 0: T1 algebraic, no lag)",
    "growth rate of the w_P cycle amplitudes, RFTC, literal Eq. (47)",
    _growth("s711_rftc_literal", "P.w", True, 5.0),
    reason="the mechanism of claim 6.2-c': without the T1 lag the thermal moment does no "
           "work over a cycle (compare this row's run with s711_rftc)"))
CLAIMS.append(Claim(
    "7.1.1-c", "Sec. 7.1.1, Fig. 13", "(the same for the temperature gradient)",
    "growth rate of the T1_P cycle amplitudes, RFTC",
    _growth("s711_rftc", "P.T1", True, 5.0, REFINED_711)))
CLAIMS.append(Claim(
    "7.1.1-d", "Sec. 7.1.1, Fig. 14", "the vibration amplitudes of the angular velocity and "
    "the centroidal velocity of the satellite obtained by the RFTC model also keep increasing",
    "growth rate of the hub omega_y cycle amplitudes, RFTC",
    _growth("s711_rftc", "hub.wy", True, 5.0, REFINED_711)))

# ## Sec. 7.1.2: parameter analysis (Fig. 15)
SWEEPS = {"solar-angle": ("45", "65", "80"), "specific-heat": ("460.5", "921", "1842"),
          "damping": ("1e-4", "1e-3", "1e-2")}
BASE = {"solar-angle": "65", "specific-heat": "921", "damping": "1e-4"}


def sweep_run(name: str, value: str) -> str:
    """The run of one sweep value (the base values are the Sec. 7.1.1 RFTC run)."""
    return "s711_rftc" if value == BASE[name] else f"s712_{name}_{value}"


# the growth's trend in alpha_0 (claim 7.1.2-b) on more angles than Fig. 15 shows, up to
# grazing incidence
TREND_ANGLES = ("45", "55", "65", "75", "80", "85")
for _name, _values in (*SWEEPS.items(), ("solar-angle", TREND_ANGLES)):
    for _v in _values:
        if _v != BASE[_name]:
            RUNS[sweep_run(_name, _v)] = Run("satellite_array", ("--model", "rftc", f"--{_name}",
                                                                 _v, *T711), cost=6)
FIGURES.append(Figure("fig15_sweeps", "Fig. 15: omega_y of the hub for the three sweeps", tuple(
    (f"omega_y, {name} (rad/s)", tuple(Curve(sweep_run(name, v), "hub.wy", f"{name} = {v}",
                                             ("-", "--", ":")[i]) for i, v in enumerate(values)))
    for name, values in SWEEPS.items())))


def monotonic(ms: list[Measure], expect: str) -> bool:
    """Whether each step of ``ms`` goes the ``expect`` way ('increasing'/'decreasing') by more
    than 2 errors (the errors of the two ends combined)."""
    sign = 1.0 if expect == "increasing" else -1.0
    return all(sign * (b.value - a.value) > 2 * np.hypot(a.error, b.error)
               for a, b in zip(ms, ms[1:]))


def _sweep(name: str, measure: str, expect: str, values: tuple[str, ...] | None = None):
    """Claim on the trend of the mean of w_P or the growth of omega_y along a sweep (its
    Fig. 15 values, or ``values``); expect 'decreasing'/'increasing' in the swept value."""
    def evaluate(h: "Histories") -> Outcome:
        vals = SWEEPS[name] if values is None else values
        ms = []
        for v in vals:
            r = sweep_run(name, v)
            if measure == "mean":
                ms.append(h.mean(r, "P.w", 5.0))
            else:
                ms.append(h.growth(r, "hub.wy", 5.0))
        if measure == "mean":           # "the average deflection": its size
            ms = [Measure(abs(m.value), m.error) for m in ms]
        shown = monotonic(ms, expect)
        text = ", ".join(f"{v}: {m}" for v, m in zip(vals, ms))
        top = int(np.argmax([m.value for m in ms]))
        return Outcome(f"{text} (largest at {vals[top]})", verdict(shown))
    return evaluate


CLAIMS.append(Claim(
    "7.1.2-a", "Sec. 7.1.2, Fig. 15a", "with the decrease of the solar angle, the average of "
    "the deflection increases", "|mean w_P| over whole cycles (5 s to the end) at alpha_0 = "
    "45, 65, 80 deg: decreasing in alpha_0, each step beyond 2 errors",
    _sweep("solar-angle", "mean", "decreasing")))
# ... and the same array clamped to a hub held at rest (the maneuver's scene without its
# rotation), at the largest growth's angle and near grazing: what the free hub adds
HELD_ANGLES = ("65", "85")
for _a in HELD_ANGLES:
    RUNS[f"s712_held_{_a}"] = Run("maneuver", ("--model", "rftc", "--omega-s", "0",
                                               "--solar-angle", _a, *T711),
                                  ("--omega-s", "0", "--solar-angle", _a), cost=8)
# ... and the free satellite with a hub 10x heavier (mass and inertia): between the two
HEAVY_HUB = ("--hub-mass", "20000", "--hub-inertia", "2000", "2000", "2000")
for _a in HELD_ANGLES:
    RUNS[f"s712_heavy_{_a}"] = Run("satellite_array", ("--model", "rftc", "--solar-angle", _a,
                                                       *HEAVY_HUB, *T711), cost=6)
# ... and the array starting stress-free at its own radiative balance: T_ref where the
# absorbed flux at alpha_0 equals the emission of both faces, so that T0 does not drift
BALANCED_ANGLES = ("45", "65", "85")


def radiative_balance(angle_deg: float) -> float:
    """T (K) of the array at rest whose two faces emit what its lit face absorbs at
    incidence ``angle_deg`` (Eq. 36 with T1 = 0): alpha_m S0 cos a0 = 2 zeta sigma T^4."""
    absorbed = TABLE1["absorptivity"] * TABLE1["S0"] * np.cos(np.radians(angle_deg))
    return float((absorbed / (2.0 * TABLE1["emissivity"] * STEFAN_BOLTZMANN)) ** 0.25)


for _a in BALANCED_ANGLES:
    RUNS[f"s712_balanced_{_a}"] = Run("satellite_array", (
        "--model", "rftc", "--solar-angle", _a,
        "--reference-temperature", f"{radiative_balance(float(_a)):.6g}", *T711), cost=6)


def _trend_and_held_hub(h: "Histories") -> Outcome:
    """7.1.2-b's trend, with the P.w growth near grazing relative to 65 deg for the free
    satellite and for the array on a hub held at rest."""
    out = _sweep("solar-angle", "growth", "increasing", TREND_ANGLES)(h)
    lo, hi = HELD_ANGLES
    hubs = {"free satellite": [sweep_run("solar-angle", a) for a in HELD_ANGLES],
            "10x heavier hub": [f"s712_heavy_{a}" for a in HELD_ANGLES],
            "hub held at rest": [f"s712_held_{a}" for a in HELD_ANGLES]}

    def half(r: str, t0: float, t1: float | None) -> str:
        c = cycles(*h.xy(r, "P.w"), t0, t1)
        period = f", period {c.period:.3g} s" if c is not None else ""
        return f"{h.growth(r, 'P.w', t0, t1)}{period}"

    def last_cycles(r: str) -> str:
        """Mean amplitude of the last 3 cycles: fitted with the whole run's period and with
        the second half's."""
        a = [cycles(*h.xy(r, "P.w"), t0) for t0 in (5.0, 50.0)]
        if any(c is None for c in a):
            return "too few cycles"
        whole, late = (float(np.mean(c.amplitudes[-3:])) for c in a)
        return (f"last 3 cycles' amplitude {whole:.3g} m (whole run's period) or {late:.3g} m "
                "(second half's)")

    parts = []
    for hub, runs in hubs.items():
        g = [h.growth(r, "P.w", 5.0) for r in runs]
        ratio = g[1].value / g[0].value if g[0].value != 0 else float("nan")
        halves = "; ".join(f"{a} deg {half(r, 5.0, 50.0)} then {half(r, 50.0, None)}, "
                           f"{last_cycles(r)}, P.T0 {h[r]['P.T0'][-1]:.3g} K at the end"
                           for a, r in zip(HELD_ANGLES, runs))
        parts.append(f"{hub} {g[0]} / {g[1]} 1/s (ratio {ratio:.2g}; over 5-50 s then 50-100 "
                     f"s: {halves})")
    sines = np.sin(np.radians(float(hi))) / np.sin(np.radians(float(lo)))
    return Outcome(f"{out.measure}; growth of the P.w amplitude at {lo} / {hi} deg: "
                   f"{'; '.join(parts)}; sin {hi} / sin {lo} = {sines:.2g}; "
                   f"{_balanced_trend(h)}", out.verdict)


def _balanced_trend(h: "Histories") -> str:
    """The omega_y and P.w growth along alpha_0 with each run starting stress-free at its
    radiative balance (runs s712_balanced_*), whether each increases beyond 2 errors a step,
    and the sin alpha_0 law of the rays' feedback (docs/thermal.md, 'Sun tilt')."""
    runs = [f"s712_balanced_{a}" for a in BALANCED_ANGLES]

    def periods(r: str) -> str:
        c = [cycles(*h.xy(r, "P.w"), t0, t1) for t0, t1 in ((5.0, 50.0), (50.0, None))]
        return ("too few cycles" if any(x is None for x in c) else
                f"P.w period {c[0].period:.3g} s then {c[1].period:.3g} s")

    def rising(g: list[Measure]) -> str:
        return "increasing" if monotonic(g, "increasing") else "not increasing"

    wy = [h.growth(r, "hub.wy", 5.0) for r in runs]
    w = [h.growth(r, "P.w", 5.0) for r in runs]
    each = ", ".join(
        f"{a}: {m} / {p} (T_ref {radiative_balance(float(a)):.4g} K, P.T0 "
        f"{h[r]['P.T0'][-1]:.3g} K at the end, {periods(r)})"
        for a, r, m, p in zip(BALANCED_ANGLES, runs, wy, w))
    base = np.sin(np.radians(float(BASE["solar-angle"])))
    sines = ", ".join(f"{np.sin(np.radians(float(a))) / base:.2g}" for a in BALANCED_ANGLES)
    return (f"each angle starting stress-free at its radiative balance, growth of omega_y / "
            f"P.w {each}: omega_y {rising(wy)}, P.w {rising(w)} in alpha_0; sin alpha_0 / "
            f"sin {BASE['solar-angle']} = {sines}")


CLAIMS.append(Claim(
    "7.1.2-b", "Sec. 7.1.2, Fig. 15a", "with the decrease of the solar angle, the thermally "
    "induced vibration also decreases", "growth rate of the omega_y cycle amplitudes at "
    f"alpha_0 = {', '.join(TREND_ANGLES)} deg (Fig. 15's three and more toward grazing "
    "incidence): increasing in alpha_0, each step beyond 2 errors",
    _trend_and_held_hub,
    reason="measured on the 100 s runs (scripts/paper.py --only s711_rftc s712): with Table "
           "1's T_r = 273 K for every angle the growth rises from 45 deg to its largest value "
           "(the measure) and falls from there toward grazing incidence, so the paper's trend "
           "holds only below that angle. The cause is the mean temperature: every run starts "
           "stress-free at 273 K, which is the radiative balance near 65 deg only (274.5 K); at "
           "85 deg the lit face absorbs less than both faces emit, T0 falls by 54 K over the "
           "run, the period lengthens by 5-6 % from the first half to the second and the "
           "growth stops after about 50 s, on every hub (free, 10x heavier, held at rest: runs "
           "s712_heavy_*, s712_held_*, the halves in the measure). Started stress-free at its "
           "own radiative balance (runs s712_balanced_*) each angle keeps T0 within a few "
           "kelvin and its period, and the P.w growth increases with alpha_0 at 45, 65 and 85 "
           "deg as sin alpha_0, the feedback of the rays on a tilted face (docs/thermal.md, "
           "'Sun tilt'; the omega_y growth in the same order, its last step within 2 errors): "
           "the paper's trend, under a condition the paper does not state"))
CLAIMS.append(Claim(
    "7.1.2-c", "Sec. 7.1.2, Fig. 15b", "due to the decrease of c (the increase of the thermal "
    "coefficient k/(rho c)), the thermally induced vibration also weakens",
    "growth rate of the omega_y cycle amplitudes at c = 460.5, 921, 1842: increasing in c",
    _sweep("specific-heat", "growth", "increasing")))
CLAIMS.append(Claim(
    "7.1.2-d", "Sec. 7.1.2, Fig. 15c", "with the increase of the structural damping "
    "coefficient, the vibration amplitude attenuates", "growth rate of the omega_y cycle "
    "amplitudes at mu = 1e-4, 1e-3, 1e-2 1/s: decreasing in mu",
    _sweep("damping", "growth", "decreasing")))

# ## Sec. 7.1.3: a maneuvering satellite (Figs. 16-19)
for _m in ("rftc", "rfct", "rfc"):
    RUNS[f"s713_{_m}"] = Run("maneuver", ("--model", _m), ("--pictures", "2", "4"), cost=18)
RUNS["s713_rftc_literal"] = Run("maneuver", ("--model", "rftc", "--heat-variant", "literal"),
                                cost=18)
RUNS["s713_rftc_hub_shadow"] = Run("maneuver", ("--model", "rftc", "--shadow", "on"), cost=20)
# the sun rising over t_s instead of switching on at t = 0 (the cause of RFCT's vibration)
RUNS["s713_rfct_sun_rise"] = Run("maneuver", ("--model", "rfct", "--sun-rise", "25",
                                              "--t-end", "100"),
                                 ("--sun-rise", "2", "--t-end", "4"), cost=6)
# ... and RFTC's first ramp with the sun rising over it (what the stress of claim 7.1.3-f is)
RUNS["s713_rftc_sun_rise"] = Run("maneuver", ("--model", "rftc", "--sun-rise", "25",
                                              "--t-end", "30"),
                                 ("--sun-rise", "2", "--t-end", "3"), cost=2)
RUNS["s711_rftc_literal"] = Run("satellite_array", ("--model", "rftc", "--heat-variant",
                                                    "literal", *T711), cost=6)
# the attitude the maneuver ends in: the hub has turned by theta(t_b) of Eq. (54) about y, so
# the rays s = [sin a0, 0, -cos a0] reach the array as A(theta_b)^T s in its own frame: their
# incidence on its upper face and the direction of their in-plane component (Sun.azimuth);
# the free satellite of Sec. 7.1.1 under that sun (claim 7.1.3-d)
_s_body = CardanFrame("xyz").matrix(np.array([0.0, maneuver_angle(200.0), 0.0])).T @ \
    Sun(1.0, np.radians(TABLE1["solar_angle_deg"])).direction
ALPHA_RELEASE = float(np.degrees(np.arccos(-_s_body[2])))
AZIMUTH_RELEASE = float(np.degrees(np.arctan2(_s_body[1], _s_body[0]))) % 360.0
RUNS["s713_release_attitude"] = Run("satellite_array", (
    "--model", "rftc", "--solar-angle", f"{ALPHA_RELEASE:.6g}",
    "--sun-azimuth", f"{AZIMUTH_RELEASE:.6g}", *T711), cost=6)
FIGURES.append(Figure("fig16_omega",
                      "Fig. 16: omega_y, prescribed by Eq. (54) to t_b, then free", (
    ("omega_y (rad/s)", (Curve("s713_rftc", "hub.wy", "hub"),)),)))
FIGURES.append(Figure("fig18_maneuver", "Fig. 18: w and T1 at P, RFTC / RFCT / RFC", (
    ("w at P (m)", (Curve("s713_rftc", "P.w", "RFTC"), Curve("s713_rfct", "P.w", "RFCT", "--"),
                    Curve("s713_rfc", "P.w", "RFC", ":"))),
    ("w at P, variants (m)", (Curve("s713_rftc", "P.w", "RFTC"),
                              Curve("s713_rftc_literal", "P.w", "RFTC, Eq. 47 literally", "--"),
                              Curve("s713_rftc_hub_shadow", "P.w", "RFTC, hub's shadow", ":"))),
    ("T1 at P (K/m)", (Curve("s713_rftc", "P.T1", "RFTC"),
                       Curve("s713_rfct", "P.T1", "RFCT", "--"))))))
FIGURES.append(Figure("fig19_phase", "Fig. 19: phase diagrams of P", (
    ("RFTC", (Curve("s713_rftc", "P.w", "RFTC"),)), ("RFCT", (Curve("s713_rfct", "P.w", "RFCT"),)),
    ("RFC", (Curve("s713_rfc", "P.w", "RFC"),))), phase=True))
FIGURES.append(Figure("fig17_stress", "Fig. 17: von Mises stress during the maneuver (RFTC)",
                      pictures=tuple(("s713_rftc", 25.0 * k) for k in (1, 2, 4, 8))))


def _maneuver_times() -> tuple[float, float]:
    """(t_s, t_b) of the maneuver runs (the quick runs use t_b = 16 s)."""
    t_b = 16.0 if QUICK else 200.0
    return t_b / 8.0, t_b


def _rfc_ramps(h: "Histories") -> Outcome:
    t_s, t_b = _maneuver_times()
    t, w = h.xy("s713_rfc", "P.w")
    t0, t1 = t_s + 0.5 * (t_b - 2 * t_s), t_b - t_s      # the steady half of the constant phase
    ramp = peak(*window(t, w, 0.0, t_s))
    _, ws = window(t, w, t0, t1)
    steady = float(np.max(np.abs(ws - ws.mean()))) if len(ws) else float("nan")
    ratio = steady / ramp.value if ramp.value > 0 else float("inf")
    wd = np.gradient(w, t)
    rate = peak(*window(t, wd, t0, t1)).value / max(peak(*window(t, wd, 0.0, t_s)).value, 1e-300)
    return Outcome(f"vibration amplitude max|w - mean w| in the steady second half of the "
                   f"constant phase {steady:.3g} m / max|w| in the first ramp {ramp.value:.3g} m "
                   f"= {ratio:.3g} (in dw/dt: {rate:.3g})", verdict(ratio < 0.1))


CLAIMS.append(Claim(
    "7.1.3-a", "Sec. 7.1.3, Fig. 18", "in the RFC model, except for the acceleration and "
    "deceleration phases of omega_y, the deflection of P maintains a small-amplitude vibration",
    "vibration amplitude of w_P in the second half of the constant-rate phase relative to the "
    "deflection in the first ramp (< 0.1)",
    _rfc_ramps))


def _periodic(run: str, expect: bool):
    def evaluate(h: "Histories") -> Outcome:
        t_s, t_b = _maneuver_times()
        # the scene repeats after one hub revolution at omega_s (100 s; the quick runs'
        # constant phase is shorter: half of it)
        rev = 0.5 * (t_b - 2 * t_s) if QUICK else 2 * np.pi / (np.pi / 50.0)
        t, T1 = h.xy(run, "P.T1")
        c = lag_correlation(t, T1, rev, t_s, t_b - t_s)
        var = float(np.std(window(t, T1, t_s, t_b - t_s)[1]))
        # the deflection's mean motion: w averaged over 10 s (the vibration on top of it
        # has its own period)
        _, w = h.xy(run, "P.w")
        n = max(1, min(len(w), int(round(10.0 / float(np.median(np.diff(t)))))))
        cw = lag_correlation(t, np.convolve(w, np.ones(n) / n, mode="same"), rev, t_s,
                             t_b - t_s)
        ok = (c.value > 0.5 and cw.value > 0.5 and var > 1.0) if expect else \
            (var < 1.0 or c.value < 0.5)
        return Outcome(f"T1_P: std {var:.3g} K/m in the constant phase, correlation over one "
                       f"revolution ({rev:.3g} s) {c}; w_P averaged over 10 s: {cw}",
                       verdict(ok))
    return evaluate


CLAIMS.append(Claim(
    "7.1.3-b", "Sec. 7.1.3, Fig. 18", "for t < 200 s the RFTC model gives a periodic deflection "
    "and a periodic variation of the temperature gradient", "T1_P in the constant-rate phase: "
    "varies (std > 1 K/m), and it and w_P averaged over 10 s repeat after one hub revolution "
    "(correlation of y(t) and y(t + 100 s) > 0.5)",
    _periodic("s713_rftc", True)))
CLAIMS.append(Claim(
    "7.1.3-c", "Sec. 7.1.3, Fig. 18", "the deflection and the temperature gradient obtained by "
    "the RFCT model show neither periodic variation nor amplitude growing",
    "T1_P in the constant-rate phase: constant (std < 1 K/m) or not repeating",
    _periodic("s713_rfct", False)))


def _after_release(h: "Histories") -> Outcome:
    _, t_b = _maneuver_times()
    g = h.growth("s713_rftc", "P.w", t_b + 5.0)
    measure = f"growth of the w_P amplitude after t_b, the hub released: {g} 1/s"
    if "s713_release_attitude" in h and "s711_rftc" in h:
        at = h.growth("s713_release_attitude", "P.w", 5.0)
        ref = h.growth("s711_rftc", "P.w", 5.0)
        measure += (f"; the free satellite under the sun of the final attitude (incidence "
                    f"{ALPHA_RELEASE:.3g} deg, in-plane rays from the tip toward the root, "
                    f"azimuth {AZIMUTH_RELEASE:.3g} deg): {at} 1/s; under the initial sun "
                    f"({TABLE1['solar_angle_deg']:g} deg, from the root toward the tip): "
                    f"{ref} 1/s")
    return Outcome(measure, verdict(g.exceeds(0.0)))


CLAIMS.append(Claim(
    "7.1.3-d", "Sec. 7.1.3, Fig. 18", "for t > 200 s, with the release of the applied angular "
    "velocity, the amplitude of vibration obtained by the RFTC model keeps increasing slowly",
    "growth rate of the w_P cycle amplitudes after t_b + 5 s (> 2 errors above 0)",
    _after_release,
    reason="the maneuver ends with the hub turned by 3.5 pi (Eq. 54), so the sun that shone "
           "65 deg off the array's normal from the root's side now shines 25 deg off it from "
           "the tip's side: the free satellite under that sun (run s713_release_attitude, in the "
           "measure) decays at about the rate of the released maneuver, while under the "
           "initial sun it grows. The decay after t_b is therefore that of the final "
           "attitude, with the hub released as the paper has it"))


def _band_std(h: "Histories", run: str, start: float, duration: float,
              f_cut: float = 0.1) -> tuple[float, float]:
    """(low, high) standard deviation of w_P below / above ``f_cut`` (Hz) over the window
    (periodogram of the detrended window)."""
    t, w = h.xy(run, "P.w")
    share = high_frequency_fraction(t, w, f_cut, start, duration).value
    tw, ww = window(t, w, start, duration)
    var = float(np.var(ww - np.polyval(np.polyfit(tw, ww, 1), tw))) if len(tw) > 2 else 0.0
    return np.sqrt((1.0 - share) * var), np.sqrt(share * var)


def _phase(h: "Histories") -> Outcome:
    t_s, t_b = _maneuver_times()
    # 0.1 Hz: above the hub's sweep (0.01 Hz), below the array's first bending mode (0.18 Hz)
    parts = {m: _band_std(h, f"s713_{m}", t_s, t_b - t_s) for m in ("rftc", "rfct", "rfc")}
    (lo_tc, hi_tc), (lo_ct, hi_ct), (_, hi_c) = parts["rftc"], parts["rfct"], parts["rfc"]
    ok = (min(lo_tc, hi_tc) > 0.1 * max(lo_tc, hi_tc)      # RFTC: both motions
          and lo_ct > hi_ct                              # RFCT: low-frequency vibration
          and hi_c < 0.1 * hi_tc)                        # RFC: no vibration
    # the cause of RFCT's vibration: the same window of the run with the sun rising over t_s
    end = float(h["s713_rfct_sun_rise"]["t"][-1])
    _, hi_rise = _band_std(h, "s713_rfct_sun_rise", t_s, end - t_s)
    _, hi_on = _band_std(h, "s713_rfct", t_s, end - t_s)
    return Outcome("w_P in the constant phase, std below / above 0.1 Hz: " + ", ".join(
        f"{m.upper()} {lo:.3g} / {hi:.3g} m" for m, (lo, hi) in parts.items()) +
        f"; RFCT above 0.1 Hz over {t_s:.3g}-{end:.3g} s: {hi_on:.3g} m with the sun "
        f"switched on at t = 0, {hi_rise:.3g} m with the sun rising over t_s "
        f"({hi_rise / hi_on:.2g} of it)", verdict(ok))


CLAIMS.append(Claim(
    "7.1.3-e", "Sec. 7.1.3, Fig. 19", "the RFTC phase diagram shows low-frequency periodic "
    "motion as well as the high-frequency thermally induced vibration, the RFCT one low-"
    "frequency thermal vibrations on the RFC motion, the RFC one a periodic motion without "
    "vibration", "w_P's standard deviation below and above 0.1 Hz (periodogram of the "
    "detrended constant phase): RFTC both (the smaller > 10 % of the larger), RFCT more below "
    "than above, RFC's above < 10 % of RFTC's", _phase,
    reason="RFTC and RFC behave as the paper says; RFCT vibrates above 0.1 Hz, about as "
           "much as RFTC, from the first seconds on and at a constant amplitude: the sun "
           "switched on at t = 0 is a step of the thermal moment (T1 rises with tau = "
           "0.19 s), which excites the first bending mode (0.18 Hz) with the static thermal "
           "deflection as its amplitude, and C = mu M with mu = 1e-4 1/s leaves it undamped "
           "(damping ratio mu / (2 omega_1) = 4e-5). With the sun rising over t_s instead "
           "(run s713_rfct_sun_rise, the measure's last part) that vibration falls to a "
           "few per cent: the paper's RFCT curves, without it, cannot come from a sudden "
           "start of this structure; the paper does not say how its sun starts"))

def _first_ramp_arrivals(h: "Histories", run: str) -> tuple[list[float], float, float]:
    """Per quarter of the array, root to tip, the first time in the first ramp of Eq. (54)
    that its largest von Mises stress (top face) reaches half its peak in that ramp; the
    output interval; the share of all output times whose largest stress is in the root
    quarter. Raises ValueError if the ramp holds fewer than two outputs."""
    pts, _, times, vm = h.fields(run, "von_mises_top")
    x = pts[:, 0] - pts[:, 0].min()                   # distance from the root (reference)
    length = float(x.max())
    keep = times > times[0]
    at_root = float(np.mean(x[np.argmax(vm[keep], axis=1)] <= 0.25 * length))
    t_s, _ = _maneuver_times()
    first = keep & (times <= t_s)
    if first.sum() < 2:
        raise ValueError(f"{first.sum()} output(s) in the first ramp of {run}")
    bins = np.linspace(0.0, length, 5)
    arrival = []
    for a, b in zip(bins[:-1], bins[1:]):
        v = vm[first][:, (x >= a) & (x <= b)].max(axis=1)
        arrival.append(float(times[first][np.argmax(v >= 0.5 * v.max())]))
    return arrival, float(np.min(np.diff(times))), at_root


def _stress_wave(h: "Histories") -> Outcome:
    t_s, _ = _maneuver_times()
    try:
        arrival, t_out, at_root = _first_ramp_arrivals(h, "s713_rftc")
    except ValueError as e:
        return Outcome(str(e), "not testable", "too few outputs in the first ramp")

    def listed(a: list[float]) -> str:
        return ", ".join(f"{v:.3g}" for v in a)
    measure = (f"largest stress within the root quarter at {at_root:.0%} of the output times; "
               f"in the first ramp (t <= {t_s:g} s) each quarter, root to tip, first reaches "
               f"half its peak at t = {listed(arrival)} s (outputs every {t_out:.3g} s)")
    if "s713_rftc_sun_rise" in h:
        try:
            rising = _first_ramp_arrivals(h, "s713_rftc_sun_rise")[0]
            measure += f"; with the sun rising over t_s: {listed(rising)} s"
        except ValueError:
            pass
    outward = all(b >= a for a, b in zip(arrival, arrival[1:]))
    if outward and arrival[-1] - arrival[0] < t_out:
        return Outcome(measure, "not testable", "the arrivals lie within one output "
                       "interval: the fields are written too rarely to see the front move")
    return Outcome(measure, verdict(at_root > 0.5 and outward))


CLAIMS.append(Claim(
    "7.1.3-f", "Sec. 7.1.3, Fig. 17", "the stress concentration mainly occurs at the roots of "
    "the solar array, and the stress wave gradually spreads toward the free edge",
    "von Mises (top face) of fields.xdmf: share of output times whose maximum lies in the "
    "quarter next to the root (> 50 %), and, over the first ramp (the paper's 'initially'), "
    "the time each quarter first reaches half its peak in it, non-decreasing from root to "
    "tip", _stress_wave,
    reason="the stress is largest at the root, as the paper says, but no front travels "
           "from the root outward: the three outer quarters reach half their first-ramp "
           "peak before the root quarter does. With the sun switched on at t = 0 they do so "
           "within the first second, since the thermal load reaches the whole array at once; "
           "with the sun rising over t_s (run s713_rftc_sun_rise) they still do, and peak in "
           "the middle of the ramp, where the hub's angular acceleration is largest. The "
           "root's stress keeps growing to the end of the ramp"))


# ## Sec. 7.2: deployment of the array (Figs. 20-28)
RUNS["s72_basic"] = Run("deploy_array", (), ("--pictures", "0.5", "1"), cost=40)
RUNS["s72_no_contact"] = Run("deploy_array", ("--contact", "off"), ("--pictures", "1"), cost=45)
RUNS["s72_no_thermal"] = Run("deploy_array", ("--thermal", "off"), cost=40)
RUNS["s72_fast"] = Run("deploy_array", ("--drive", "fast"), cost=40)
RUNS["s72_slow"] = Run("deploy_array", ("--drive", "slow"), cost=40)
# the refined runs, the error bars of the Sec. 7.2 numbers: the half step over the whole
# run; the finer mesh (4x the cells) to the drive's end t3 = 120 s, which covers the claims
# that rest on the deployment itself (contact, first light of P)
RUNS["s72_basic_dt"] = Run("deploy_array", ("--dt", "0.025"), ("--dt", "0.05"), cost=80)
RUNS["s72_basic_nx8"] = Run("deploy_array", ("--nx", "8", "--t-end", "120"),
                            ("--nx", "4", "--t-end", "1"), cost=50)
# the contact study of Sec. 7.2.1 over the first 60 s: STS only, and the paper's s0 read
# literally (panel 1 stowed against the satellite face, docs/deployment.md)
T72_STUDY = ("--t-end", "60")
RUNS["s72_sts_only"] = Run("deploy_array", ("--strs", "off", *T72_STUDY), ("--t-end", "1"),
                           cost=12)
RUNS["s72_face_desc"] = Run("deploy_array", ("--stowed", "face_desc", *T72_STUDY),
                            ("--t-end", "1"), cost=14)
RUNS["s72_face_desc_sts_only"] = Run("deploy_array", ("--stowed", "face_desc", "--strs", "off",
                                                      *T72_STUDY), ("--t-end", "1"), cost=10)
REFINED_72 = ("s72_basic_dt", "s72_basic_nx8")     # error bars of the Sec. 7.2 numbers
# the same run with the kernels' sums in IEEE order: after the drive stops the held array
# amplifies round-off (docs/deployment.md), so the numbers taken after it carry the spread
# over this twin and the half step
RUNS["s72_basic_ieee"] = Run("deploy_array", (), ("--pictures", "1"), cost=40,
                             env=(("RFTC_JIT_CFLAGS", "-O3 -g0"),))
AFTER_DRIVE_72 = ("s72_basic_dt", "s72_basic_ieee")  # ... of those after the drive's end
RUNS["s72_no_thermal_ieee"] = Run("deploy_array", ("--thermal", "off"), cost=40,
                                  env=(("RFTC_JIT_CFLAGS", "-O3 -g0"),))
AFTER_DRIVE_ERROR = "error: the half-step run and the IEEE-order twin"
FIGURES.append(Figure("fig21_deployment", "Fig. 21: configurations and von Mises stress",
                      pictures=tuple(("s72_basic", t) for t in (30.0, 60.0, 90.0, 120.0, 200.0))))
FIGURES.append(Figure("fig22_gradients", "Fig. 22: T1 at P, B, Q", (
    ("T1 (K/m)", (Curve("s72_basic", "P.T1", "P"), Curve("s72_basic", "B.T1", "B", "--"),
                  Curve("s72_basic", "Q.T1", "Q", ":"))),)))
FIGURES.append(Figure("fig23_contact_pictures", "Fig. 23: contact (left) and no contact at t = 30 s",
                      pictures=(("s72_basic", 30.0), ("s72_no_contact", 30.0))))
FIGURES.append(Figure("fig24_contact", "Fig. 24: x of B and P with and without contact", (
    ("x_B (m)", (Curve("s72_basic", "B.x", "contact"), Curve("s72_no_contact", "B.x", "no contact", "--"))),
    ("x_P (m)", (Curve("s72_basic", "P.x", "contact"), Curve("s72_no_contact", "P.x", "no contact", "--"))))))
FIGURES.append(Figure("fig25_thermal", "Fig. 25a: z of Q, thermal vs no thermal", (
    ("z_Q (m)", (Curve("s72_basic", "Q.z", "thermal"), Curve("s72_no_thermal", "Q.z", "no thermal", "--"))),)))
FIGURES.append(Figure("fig26_deflection", "Fig. 26: deflection of P, thermal vs no thermal", tuple(
    (f"{c} at P (m)", (Curve("s72_basic", f"P.{c}", "thermal"),
                       Curve("s72_no_thermal", f"P.{c}", "no thermal", "--"))) for c in "uvw")))
FIGURES.append(Figure("fig27_drives", "Fig. 27: drive d(t) of Eq. (55), three speeds", (
    ("d (m)", (Curve("s72_basic", "drive.d", "basic"), Curve("s72_fast", "drive.d", "fast", "--"),
               Curve("s72_slow", "drive.d", "slow", ":"))),)))
FIGURES.append(Figure("fig28_drives", "Fig. 28: x and v_x of P, three drive speeds", (
    ("x_P (m)", (Curve("s72_basic", "P.x", "basic"), Curve("s72_fast", "P.x", "fast", "--"),
                 Curve("s72_slow", "P.x", "slow", ":"))),
    ("v_x at P (m/s)", (Curve("s72_basic", "P.vx", "basic"), Curve("s72_fast", "P.vx", "fast", "--"),
                        Curve("s72_slow", "P.vx", "slow", ":"))))))


def _shadow_exit(run: str, refined: tuple[str, ...] = (), also: tuple[str, ...] = ()):
    """First light of P on ``run``, its error the spread over ``refined``; ``also``: runs
    listed in the measure only."""
    def evaluate(h: "Histories") -> Outcome:
        # |T1_P| over the time all runs cover (the refined ones end with the drive)
        t_common = min(float(h.xy(r, "P.T1")[0][-1]) for r in (run, *refined, *also)
                       if r in h)

        def magnitude(r: str) -> tuple[np.ndarray, np.ndarray]:
            t, T1 = window(*h.xy(r, "P.T1"), None, t_common)
            return t, np.abs(T1)
        t, T1 = magnitude(run)
        level = 0.01 * float(np.max(T1)) if len(T1) else float("nan")
        base = first_time(t, T1, level)
        others = {r: first_time(*magnitude(r), level) for r in refined if r in h}
        tp = spread(base, others.values())
        expect, tol = 50.0, 10.0                 # the paper's "t < 50 s", +- 20 %
        runs = ", ".join(f"{r} {m.value:.3g} s" for r, m in others.items())
        listed = ", ".join(f"{r} {first_time(*magnitude(r), level).value:.3g} s"
                           for r in also if r in h)
        measure = f"T1_P first exceeds 1 % of its peak at t = {tp} s" + \
            (f" ({run} {base.value:.3g} s, {runs})" if others else "") + \
            (f"; not resolving the panel-satellite contact: {listed}" if listed else "")
        if tp.error > tol:
            return Outcome(measure, "not testable", "the refined runs differ by more than the "
                           "tolerance: the time is not converged")
        return Outcome(measure, verdict(np.isfinite(tp.value) and abs(tp.value - expect) <= tol))
    return evaluate


CLAIMS.append(Claim(
    "7.2-a", "Sec. 7.2, Fig. 22", "for t < 50 s, the temperature gradient at point P has a zero "
    "value: P is in the shadow region", "first time |T1_P| exceeds 1 % of its peak (50 s +- 20 %)",
    _shadow_exit("s72_basic", REFINED_72),
    reason="P is first lit after the paper's 50 s + 20 %: panel 1 folds about A toward the "
           "satellite face, which stops it (STRS, row 7.2.1-c) and holds P in the shade of "
           "panels 1-2 until the drive lifts them off (docs/deployment.md, 'The "
           "panel-satellite contact'). The paper's s0 read literally lights P within seconds "
           "(row 7.2-a-s0)"))
CLAIMS.append(Claim(
    "7.2-a-s0", "Sec. 7.2, Fig. 22, Eq. (55)'s s0 read literally", "(the same, with panel 1 "
    "stowed against the satellite face so that D starts at s0 = 0.25 L^P cos(theta0/2); "
    "`--stowed face_desc`, 60 s)", "first time |T1_P| exceeds 1 % of its peak (50 s +- 20 %)",
    _shadow_exit("s72_face_desc"),
    reason="panel 1 stowed upright against the face catches the sun at a glancing angle as "
           "soon as it tilts"))


def _heating_rates(h: "Histories") -> Outcome:
    t, TB = h.xy("s72_basic", "B.T1")
    _, TQ = h.xy("s72_basic", "Q.T1")
    t_end = float(t[-1])
    k = t <= 0.25 * t_end
    # |T1|: the panels of the zig-zag face alternately up and down in their material frame
    rB = np.polyfit(t[k], np.abs(TB[k]), 1)[0] if k.sum() > 2 else float("nan")
    rQ = np.polyfit(t[k], np.abs(TQ[k]), 1)[0] if k.sum() > 2 else float("nan")
    return Outcome(f"mean d|T1|/dt over the first quarter of the run: B {rB:.3g}, Q {rQ:.3g} "
                   "K/(m s)",
                   verdict(rB < rQ))


CLAIMS.append(Claim(
    "7.2-b", "Sec. 7.2, Fig. 22", "since one of the plates connecting the point B is in the "
    "shadow region at the initial stage, the temperature gradient rate at point B is lower "
    "than that at point Q", "mean dT1/dt over the first quarter of the run, B < Q",
    _heating_rates))


def _final_gradients(h: "Histories") -> Outcome:
    def final(run: str) -> list[float]:
        return [abs(h[run][f"{p}.T1"][-1]) for p in "PBQ"]

    def spread_of(run: str) -> Measure:
        vals = final(run)
        return Measure((max(vals) - min(vals)) / max(abs(np.mean(vals)), 1e-300), 0.0)
    vals = final("s72_basic")
    rel = h.over("s72_basic", AFTER_DRIVE_72, spread_of)
    return Outcome(f"T1 at the end: P {vals[0]:.4g}, B {vals[1]:.4g}, Q {vals[2]:.4g} K/m "
                   f"(spread {rel} of the mean; {AFTER_DRIVE_ERROR})",
                   verdict(rel.value + rel.error < 0.05))


CLAIMS.append(Claim(
    "7.2-c", "Sec. 7.2, Fig. 22", "finally, the solar panels are fully deployed, and the "
    "temperature gradients of the three points are the same",
    "spread of |T1| at P, B, Q at the end of the run (< 5 % of the mean)", _final_gradients))


def _penetration(run: str, expect_inside: bool, refined: tuple[str, ...] = ()):
    def evaluate(h: "Histories") -> Outcome:
        xb, xp = (h.over(run, refined, lambda r, c=c: minimum(*h.xy(r, c)))
                  for c in ("B.x", "P.x"))
        inside = min(xb.value, xp.value) < 1.0 - 0.01     # the satellite face is x = 1 m
        ok = inside if expect_inside else not inside
        return Outcome(f"min x_B {xb} m, min x_P {xp} m", verdict(ok))
    return evaluate


CLAIMS.append(Claim(
    "7.2.1-a", "Sec. 7.2.1, Figs. 23-24", "without contact, the coordinates x of B and P fall "
    "below 1: the panels penetrate into the satellite", "min x_B, min x_P without contact "
    "(< 0.99 m)", _penetration("s72_no_contact", True)))
CLAIMS.append(Claim(
    "7.2.1-b", "Sec. 7.2.1, Fig. 23a", "with contact the solar array deploys properly without "
    "overpenetration", "min x_B, min x_P with contact (>= 0.99 m)",
    _penetration("s72_basic", False, REFINED_72)))


def _panel_stresses(h: "Histories") -> Outcome:
    def von_mises(run: str):
        """(points, node plate, times, von Mises of either face (times, nodes)) of a run."""
        X, node_plate, times, top = h.fields(run, "von_mises_top")
        bottom = h.fields(run, "von_mises_bottom")[3]
        return X, node_plate, times, np.maximum(np.nan_to_num(top), np.nan_to_num(bottom))
    X, node_plate, times, vm = von_mises("s72_basic")
    # each panel's nodes off its two hinge lines (the panels' reference x spans one length)
    ends = [np.isclose(X[:, 0], X[node_plate == p, 0].min()) |
            np.isclose(X[:, 0], X[node_plate == p, 0].max()) for p in (1, 2, 3, 4)]
    rows, held, as_paper, largest, on_hinge = [], [], [], [], 0
    for t_paper in (30.0, 60.0, 90.0, 120.0, 200.0):
        k = int(np.argmin(np.abs(times - t_paper)))
        per = [float(vm[k, node_plate == p].max()) for p in (1, 2, 3, 4)]
        off = [float(vm[k, (node_plate == p) & ~e].max()) for p, e in zip((1, 2, 3, 4), ends)]
        on_hinge += sum(a > b for a, b in zip(per, off))
        largest.append(max(per))
        inner, outer = max(per[0], per[1]), max(per[2], per[3])
        if t_paper <= 60.0:
            held.append(inner > outer)
        elif t_paper <= 120.0:
            held.append(outer > inner)
        else:
            held.append(max(per) / max(min(per), 1e-300) < 1.5)
        if held[-1]:
            as_paper.append(f"{times[k]:.3g} s")
        rows.append(f"t = {times[k]:.3g} s: " + "/".join(f"{v:.3g}" for v in per)
                    + " (off the hinge lines " + "/".join(f"{v:.3g}" for v in off) + ")")
    _, _, tc, cold = von_mises("s72_no_thermal")
    strs = [h.summary(r)["strs_max_force"] for r in ("s72_basic", "s72_no_thermal")]
    peak_cold = max(float(cold[int(np.argmin(np.abs(tc - tp)))].max())
                    for tp in (30.0, 60.0, 90.0, 120.0, 200.0))
    return Outcome("max von Mises of panels 1/2/3/4 (Pa): " + "; ".join(rows)
                   + f"; the paper's ranking holds at {', '.join(as_paper) or 'none'} of these "
                   f"times; the panel's maximum lies on a hinge line in {on_hinge} of "
                   f"{4 * len(rows)} cases; without heat (s72_no_thermal) the largest at these "
                   f"times is {peak_cold:.3g} Pa, {min(largest) / peak_cold:.2g}x or more below "
                   f"the largest with heat at each, with a peak STRS force of {strs[1]:.3g} N "
                   f"against {strs[0]:.3g} N with heat; "
                   + _held_root(h, X, node_plate, times, vm),
                   verdict(all(held)))


def _held_root(h: "Histories", X: np.ndarray, node_plate: np.ndarray, times: np.ndarray,
               vm: np.ndarray) -> str:
    """Panel 1's stress at its hinge to the satellite (the nodes that never move) against
    E alpha |T0| of the same nodes (T0: the rise above T_ref), the stress of a plate whose
    expansion along that line is held (the hinge fixes the along-edge slope r_y in the
    satellite's frame), and each panel's mean T0."""
    d = h.fields("s72_basic", "displacement")[3].reshape(len(times), len(X), -1)
    root = (node_plate == 1) & (np.linalg.norm(d, axis=2).max(axis=0) < 1e-9)
    T0 = h.fields("s72_basic", "T0")[3]
    held = TABLE1["E"] * TABLE1["alpha"]
    parts = []
    for t_paper in (30.0, 60.0, 90.0, 120.0, 200.0):
        k = int(np.argmin(np.abs(times - t_paper)))
        means = "/".join(f"{T0[k, node_plate == p].mean():.3g}" for p in (1, 2, 3, 4))
        stress, bound = float(vm[k, root].max()), held * abs(T0[k, root].mean())
        parts.append(f"{times[k]:.3g} s: {stress:.3g} against {bound:.3g} (x{stress / bound:.2g}; "
                     f"T0 of panels 1/2/3/4 {means} K)")
    return (f"panel 1 on its {int(root.sum())} nodes at the satellite hinge, largest von Mises "
            "against E alpha |T0| of their mean T0 (Pa): " + "; ".join(parts))


CLAIMS.append(Claim(
    "7.2-d", "Sec. 7.2, Fig. 21", "due to contact, the stresses of panels 1 and 2 are greater "
    "than those of panels 3 and 4 at t = 30 s and 60 s; panels 3 and 4 experience greater "
    "thermal stress at 90 s and 120 s; after deployment the stress distribution of the four "
    "panels is relatively balanced", "largest von Mises stress (either face) of each panel "
    "in fields.xdmf at the output time nearest to 30, 60, 90, 120, 200 s: (1, 2) > (3, 4), then "
    "(3, 4) > (1, 2), then max/min over the panels < 1.5", _panel_stresses,
    reason="the stresses are thermal: without heat, with the same drive and a stronger "
           "panel-satellite contact, the largest stress at these times is far below the "
           "largest with heat (the measure), so contact does not set the ranking where it "
           "holds (the measure). It fails at one place, panel 1's hinge to the satellite at A. "
           "Panel 1's maximum lies there and follows E alpha |T0| of those nodes by a nearly "
           "constant factor from 90 s on (the measure): that hinge fixes the along-edge slope "
           "r_y in the satellite's frame and so holds the panel's expansion along the hinge "
           "line, which the hinges between panels, moving with both panels, do not. As panel "
           "1 warms after 90 s (the panels' T0 in the measure) that held stress grows, and from "
           "120 s on panel 1 carries more than any other panel, off the hinge lines too, while "
           "the others, free to expand, relax: the four are not balanced after deployment"))


def _contact_window(run: str):
    def evaluate(h: "Histories") -> Outcome:
        d = h[run]
        active = (d["sts.active"] > 0) | (d["strs.active"] > 0 if "strs.active" in d else False)
        if not active.any():
            return Outcome("no contact point is ever active", verdict(False))
        t, on = d["t"], active.astype(int)
        starts = np.flatnonzero(np.diff(on, prepend=0) > 0)
        ends = np.flatnonzero(np.diff(on, append=0) < 0)
        spans = ", ".join(f"{t[a]:.3g}-{t[b]:.3g}" for a, b in zip(starts, ends))
        at = [bool(np.interp(tp, t, on.astype(float)) > 0) for tp in (30.0, 60.0)]
        return Outcome(f"contact active over {spans} s; at 30 s: {at[0]}, at 60 s: {at[1]}",
                       verdict(at[0] and at[1]))
    return evaluate


CLAIMS.append(Claim(
    "7.2-d-contact", "Sec. 7.2, Fig. 21", "(the stresses of panels 1 and 2 at 30 s and 60 s "
    "are due to contact)", "times at which any contact point (STS or STRS) is active; "
    "contact at both 30 s and 60 s", _contact_window("s72_basic"),
    reason="panel 1 rests on the satellite face at 30 s and has lifted off it for a few "
           "seconds at 60 s (the spans in the measure; the short early spans are the "
           "panel-panel contact). Where contact acts it does not make the stresses: the run "
           "without heat, whose contact is stronger, has far less stress (row 7.2-d)"))


def _both_elements(h: "Histories") -> Outcome:
    """Both forces on the default run and its refined twins (REFINED_72)."""
    runs = [r for r in ("s72_basic", *REFINED_72) if r in h]
    peaks = {r: (float(np.max(h[r]["sts.force"])), float(np.max(h[r]["strs.force"])))
             for r in runs}
    shown = {r: sts > 0 and strs > 0 for r, (sts, strs) in peaks.items()}
    measure = "peak normal force STS / STRS: " + "; ".join(
        f"{r} {sts:.3g} / {strs:.3g} N" for r, (sts, strs) in peaks.items())
    if len(set(shown.values())) > 1:
        return Outcome(measure, "not testable", "the runs resolving the contact disagree")
    return Outcome(measure, verdict(all(shown.values())))


CLAIMS.append(Claim(
    "7.2.1-c", "Sec. 7.2.1", "the deployment requires a combination of STS and STRS contact "
    "elements to avoid mutual penetration", "both the panel-panel (STS) and the panel-satellite "
    "(STRS) force are non-zero at some time", _both_elements,
    reason="panels 1-2 fold down into the triangle A-P-B at once; STS keeps it from "
           "inverting and STRS stops panel 1 where it folds onto the satellite face about A "
           "(docs/deployment.md, 'The panel-satellite contact'). Row 7.2.1-c-s0 gives the "
           "paper's s0 read literally"))


def _strs_needed(both: str, sts_only: str):
    """The paper: without STRS the panels go into the satellite. From the run with STS only:
    min x of B and P (< 0.99 m: needed) and how far it departs from the run with both."""
    def evaluate(h: "Histories") -> Outcome:
        a, b = h[both], h[sts_only]
        n = int(np.searchsorted(a["t"], b["t"][-1], side="right"))
        apart = np.maximum(*(np.abs(np.interp(a["t"][:n], b["t"], b[c]) - a[c][:n])
                             for c in ("P.x", "B.x")))
        dx = float(apart.max())
        mins = [float(np.min(b[c])) for c in ("B.x", "P.x")]
        sts = float(np.max(a["sts.force"]))
        first = f"{a['t'][np.argmax(apart > 1e-3)]:.3g} s" if (apart > 1e-3).any() else "never"
        strs = a["strs.active"] > 0
        acts = (f"STRS acts from {a['t'][strs][0]:.3g} s, at most "
                f"{h.summary(both)['strs_max_penetration'] * 1e3:.2g} mm deep"
                if strs.any() else "STRS never acts")
        return Outcome(f"STS only: min x_B {mins[0]:.4g} m, min x_P {mins[1]:.4g} m; largest "
                       f"change of x_P, x_B from the run with both over 0-{b['t'][-1]:.3g} s: "
                       f"{dx:.2g} m, above 1 mm from {first}; with both, {acts}; peak STS "
                       f"force with both {sts:.3g} N", verdict(min(mins) < 0.99 and sts > 0))
    return evaluate


CLAIMS.append(Claim(
    "7.2.1-c-sts", "Sec. 7.2.1, Fig. 23", "(the same: without the STRS elements the panels "
    "penetrate the satellite)", "the run with STS only (`--strs off`, 60 s) against the "
    "default: min x_B, x_P < 0.99 m without STRS, and STS active with both",
    _strs_needed("s72_basic", "s72_sts_only"),
    reason="without STRS, B and P stay outside the satellite (the measure): what STRS stops "
           "is panel 1's face in the strip of about 2 cm along its hinge A, millimetres deep "
           "(the measure; docs/deployment.md, 'The panel-satellite contact'), which B and P do "
           "not show. STRS still shapes the deployment: the run without it departs from the "
           "default as soon as STRS first acts (the measure)"))
CLAIMS.append(Claim(
    "7.2.1-c-s0", "Sec. 7.2.1, Fig. 23, Eq. (55)'s s0 read literally", "(the same, with panel 1 "
    "stowed against the satellite face; `--stowed face_desc`, 60 s)", "as 7.2.1-c-sts, on the "
    "face_desc runs", _strs_needed("s72_face_desc", "s72_face_desc_sts_only"),
    reason="with panel 1 against the face, B swinging back pushes it into the satellite "
           "without STRS; the panel-panel contact is then never active"))


def _converge_after_contact(h: "Histories") -> Outcome:
    a, b = h["s72_basic"], h["s72_no_contact"]
    n = min(len(a["t"]), len(b["t"]))
    d = abs(a["P.x"][n - 1] - b["P.x"][n - 1])
    return Outcome(f"|x_P(contact) - x_P(no contact)| at the end = {d:.3g} m",
                   verdict(d < 0.01))


CLAIMS.append(Claim(
    "7.2.1-d", "Sec. 7.2.1, Fig. 24", "after the contact no longer occurs, the curves of the two "
    "contact models gradually tend to be consistent", "|x_P(contact) - x_P(none)| at the end "
    "(< 1 cm)", _converge_after_contact))


def _deployed_time(h: "Histories") -> Outcome:
    d = h["s72_basic"]
    t = d["t"]
    a = d["D.x"][-1] / 4.0 - 0.25                    # deployed panel length from x_D = 1 + L^P
    deployed = {"P": 1.0 + a, "B": 1.0 + 2 * a, "Q": 1.0 + 3 * a, "D": 1.0 + 4 * a}
    near = np.all([np.abs(d[f"{k}.x"] - x) < 0.01 for k, x in deployed.items()], axis=0)
    out = np.flatnonzero(~near)
    td = float(t[out[-1] + 1]) if len(out) and out[-1] + 1 < len(t) else (
        float(t[0]) if not len(out) else float("nan"))
    ok = np.isfinite(td) and abs(td - 120.0) <= 12.0
    return Outcome(f"x of P, B, Q, D within 1 cm of their deployed positions from t = {td:.4g} s",
                   verdict(ok))


CLAIMS.append(Claim(
    "7.2.1-e", "Sec. 7.2.1, Fig. 24", "the solar array is fully deployed at t = 120 s",
    "deployed := the hinge points P, B, Q and the tip D within 1 cm of their deployed x from "
    "then on (their z vibrates by centimetres about the thermally bent shape); 120 s +- 10 %",
    _deployed_time))


def _expansion(h: "Histories") -> Outcome:
    def tail_mean(run: str, column: str) -> Measure:
        """Mean over the last 50 s: the deployed array's vibration averaged out."""
        t, y = h.xy(run, column)
        return Measure(float(np.mean(window(t, y, float(t[-1]) - 50.0, None)[1])), 0.0)
    u, v = (h.over("s72_basic", AFTER_DRIVE_72, lambda r, c=c: tail_mean(r, c))
            for c in ("P.u", "P.v"))
    u0, v0 = tail_mean("s72_no_thermal", "P.u").value, tail_mean("s72_no_thermal", "P.v").value
    ok = (u.value - u.error > 0 and v.value - v.error > 0 and abs(u0) < 0.1 * abs(u.value)
          and abs(v0) < 0.1 * abs(v.value))
    _, node_plate, _, T0 = h.fields("s72_basic", "T0")
    free = TABLE1["alpha"] * float(T0[-1, node_plate == 1].mean()) * \
        h.summary("s72_basic")["panel_length"]
    return Outcome(f"mean over the last 50 s, thermal: u {u} m, v {v} m ({AFTER_DRIVE_ERROR}); "
                   f"no thermal: u {u0:.3g} m, v {v0:.3g} m; panel 1's free expansion "
                   f"alpha T0 L^P at the end: {free:.3g} m", verdict(ok))


CLAIMS.append(Claim(
    "7.2.2-a", "Sec. 7.2.2, Fig. 26", "the values of u and v remain zero in the no thermal "
    "model, but eventually exhibit positive expansion in the thermal model",
    "mean u_P, v_P over the last 50 s (the deployed array's vibration averaged out): > 0 with "
    "heat beyond the error, < 10 % of that without", _expansion,
    reason="v: P sits at mid-width, on the scene's plane of symmetry y = w/2 (geometry, "
           "hinges, drive and the sun along -z are all symmetric in y), so v_P = 0 up to "
           "round-off with and without heat (the measure); the paper's v must be at another "
           "point. u: after the drive's end both ends of the chain are held (D at the straight "
           "chain's length; docs/deployment.md, 'The deployed array is held at a dead point'), "
           "so the panels' expansion compresses the chain and bends it (claim 7.2.2-b) instead "
           "of moving P along x: the mean u_P with heat is a small fraction of panel 1's free "
           "expansion, of the size of its error and of the mean without heat (the measure)"))


def _after_deployment_amplitude(h: "Histories") -> Outcome:
    t_end = float(h["s72_basic"]["t"][-1])
    t3 = 120.0 if t_end > 120.0 else 0.5 * t_end      # the drive's end (quick runs: half)
    a = h.over("s72_basic", AFTER_DRIVE_72, lambda r: peak(*window(*h.xy(r, "P.w"), t3, None)))
    b = h.over("s72_no_thermal", ("s72_no_thermal_ieee",),
               lambda r: peak(*window(*h.xy(r, "P.w"), t3, None)))
    return Outcome(f"max|w_P| after t = {t3:g} s: thermal {a} m ({AFTER_DRIVE_ERROR}), "
                   f"no thermal {b} m (error: its IEEE-order twin)",
                   verdict(a.value - a.error > b.value + b.error))


CLAIMS.append(Claim(
    "7.2.2-b", "Sec. 7.2.2, Fig. 26", "when the solar array is fully deployed, the vibration "
    "amplitude of the thermal model is greater than that of the no thermal model",
    "max |w_P| after t = 120 s, thermal > no thermal", _after_deployment_amplitude))


def _drive_amplitude(h: "Histories") -> Outcome:
    ends = {"fast": 60.0, "basic": 120.0, "slow": 180.0}
    peaks, when, T1 = {}, {}, {}
    for k, t3 in ends.items():
        t, vx = window(*h.xy(f"s72_{k}", "P.vx"), t3, None)
        peaks[k] = peak(t, vx).value
        when[k] = float(t[np.argmax(np.abs(vx))] - t3) if len(t) else float("nan")
        T1[k] = float(np.interp(t3, *h.xy(f"s72_{k}", "P.T1")))
    # the basic drive's error from its twins (AFTER_DRIVE_ERROR); the fast and slow drives
    # have none, and carry the basic drive's relative error
    basic = h.over("s72_basic", AFTER_DRIVE_72,
                   lambda r: peak(*window(*h.xy(r, "P.vx"), ends["basic"], None)))
    rel = basic.error / basic.value if basic.value > 0 else float("nan")
    amps = {k: Measure(v, rel * v) for k, v in peaks.items()}
    cold = peak(*window(*h.xy("s72_no_thermal", "P.vx"), ends["basic"], None))
    ok = amps["slow"].exceeds(amps["basic"].value + 2 * amps["basic"].error) and \
        amps["basic"].exceeds(amps["fast"].value + 2 * amps["fast"].error)
    against = amps["basic"].exceeds(amps["slow"].value + 2 * amps["slow"].error) or \
        amps["fast"].exceeds(amps["basic"].value + 2 * amps["basic"].error)
    decided = (verdict(ok), "") if ok or against else (
        "not testable", "the basic drive's twins differ by more than the ranking tested")
    return Outcome("max|v_x at P| after the drive stops: " + ", ".join(
        f"{k} {v}" for k, v in amps.items()) + f" m/s ({AFTER_DRIVE_ERROR} of the basic "
        f"drive, its relative error {rel:.2g} carried to the others; basic without heat "
        f"{cold}), reached " + ", ".join(f"{when[k]:.2g}" for k in ends) + " s after the "
        "stop; T1_P at the stop " + ", ".join(f"{T1[k]:.4g}" for k in ends) + " K/m",
        *decided)


CLAIMS.append(Claim(
    "7.2.3-a", "Sec. 7.2.3, Fig. 28", "the thermal stress increases with decreasing drive speed, "
    "resulting in a greater amplitude of oscillation, especially when the plates are fully "
    "deployed", "max |v_x at P| after the drive stops: slow > basic > fast", _drive_amplitude,
    reason="the largest |v_x| comes within a second of the stop in each run (the measure "
           "gives when): it is the transient of the stop, which comes at the held array's dead "
           "point, where the motion after the drive's end follows round-off-sized changes "
           "(docs/deployment.md, 'The deployed array is held at a dead point'). The basic "
           "drive's half-step run and IEEE-order twin differ from it by more than the "
           "differences tested (the measure's relative error), so the ranking is not decided "
           "by this model. The thermal load at the stop is the same for the three drives "
           "(T1_P at the stop, in the measure, within 1 %), so a slower drive does not add "
           "thermal stress here"))


# ## Running, drawing, checking
# the scripts that draw pictures (--pictures, rftc_fem/options.py)
DRAWING_SCRIPTS = frozenset({"satellite_array", "maneuver", "deploy_array"})


def arguments(name: str, run: Run, quick: bool) -> list[str]:
    """The script's arguments for run ``name``. A quick run leaves out the full run's length
    (--t-end): --quick or the run's quick arguments set it, and an option given on the
    command line would win over --quick. A full run of a drawing script draws only the
    pictures that the figures take from it (about a second each, 124 by the scripts'
    defaults against the 10 the figures show)."""
    if quick:
        args = list(run.args)
        while "--t-end" in args:
            k = args.index("--t-end")
            del args[k:k + 2]
        return [*args, "--quick", *run.quick]
    if run.script not in DRAWING_SCRIPTS:
        return list(run.args)
    times = sorted({t for fig in FIGURES for r, t in fig.pictures if r == name})
    return [*run.args, "--pictures", *(f"{t:g}" for t in times)]


def code_key(name: str, run: Run, quick: bool) -> str:
    """Hash of everything run ``name``'s outputs depend on."""
    import dolfinx
    h = hashlib.sha256()
    parts = [run.script, arguments(name, run, quick), quick, dolfinx.__version__,
             sys.version_info[:2]]
    # the run's environment over the kernels' C flags this process passes on
    env = {k: v for k, v in (("RFTC_JIT_CFLAGS", os.environ.get("RFTC_JIT_CFLAGS")),)
           if v is not None} | dict(run.env)
    if env:
        parts.append(sorted(env.items()))
    h.update(json.dumps(parts).encode())
    files = [ROOT / "scripts" / f"{run.script}.py", ROOT / "pyproject.toml"]
    for pkg in ("rftc_fem", "forms", "meshes"):
        files += sorted((ROOT / pkg).glob("*.py"))
    for f in files:
        h.update(f.name.encode())
        h.update(source_code(f) if f.suffix == ".py" else f.read_bytes())
    return h.hexdigest()


def source_code(path: Path) -> bytes:
    """What a module computes: its syntax tree without comments, docstrings and line
    numbers, so that an edit of the documentation alone leaves the runs current."""
    tree = ast.parse(path.read_bytes(), filename=str(path))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        documented = isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef,
                                       ast.AsyncFunctionDef)) and body \
            and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str)
        if documented:
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree).encode()


def command(name: str, run: Run, out: Path, quick: bool) -> list[str]:
    """The process of run ``name`` writing into ``out``."""
    return [sys.executable, str(ROOT / "scripts" / f"{run.script}.py"),
            *arguments(name, run, quick), "--out", str(out), "--no-progress"]


def execute(name: str, run: Run, base: Path, quick: bool) -> dict:
    """Run one scene unless an identical completed run is there; returns its record."""
    out = base / "runs" / name
    key = code_key(name, run, quick)
    stamp = out / "paper_key.txt"
    summary = out / "summary.json"
    if stamp.is_file() and stamp.read_text() == key and summary.is_file():
        s = json.loads(summary.read_text())
        if s.get("status") == "completed":
            return {"name": name, "reused": True, "status": "completed", "returncode": 0,
                    "wall_time_s": s.get("wall_time_s")}
    if out.exists():
        shutil.rmtree(out)
    log = base / "logs" / f"{name}.txt"
    log.parent.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    with open(log, "w") as fh:
        proc = subprocess.run(command(name, run, out, quick), cwd=ROOT, env=child_env(**dict(run.env)),
                              stdout=fh, stderr=subprocess.STDOUT)
    wall = time.perf_counter() - start
    status = "missing summary.json"
    if summary.is_file():
        status = json.loads(summary.read_text()).get("status", "?")
        if proc.returncode == 0 and status == "completed":
            stamp.write_text(key)
    return {"name": name, "reused": False, "status": status, "returncode": proc.returncode,
            "wall_time_s": wall}


def schedule(names: list[str], workers: int) -> list[list[str]]:
    """Longest first onto the least loaded worker (the same answer on every rank)."""
    load = [0.0] * workers
    plan: list[list[str]] = [[] for _ in range(workers)]
    for n in sorted(names, key=lambda n: (-RUNS[n].cost, n)):
        w = int(np.argmin(load))
        plan[w].append(n)
        load[w] += RUNS[n].cost
    return plan


class Histories:
    """Probe histories of the runs (loaded on first use); ``h[name]`` is a dict of columns."""

    def __init__(self, base: Path, done: set[str]) -> None:
        self.base, self.done, self._cache, self._fields = base, done, {}, {}

    def __contains__(self, name: str) -> bool:
        return name in self.done

    def __getitem__(self, name: str) -> dict[str, np.ndarray]:
        if name not in self.done:
            raise KeyError(f"run {name} has no completed output (not run, or it failed)")
        if name not in self._cache:
            self._cache[name] = read_probes(self.base / "runs" / name / "probes.csv")
        return self._cache[name]

    def summary(self, name: str) -> dict:
        if name not in self.done:
            raise KeyError(f"run {name} has no completed output (not run, or it failed)")
        return json.loads((self.base / "runs" / name / "summary.json").read_text())

    def fields(self, name: str, array: str) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray]:
        """(reference points, cell plate ids, times, node values (times, nodes)) of one
        array of the run's fields.xdmf (the file is read once per run, every array)."""
        import meshio
        if name not in self.done:
            raise KeyError(f"run {name} has no completed output (not run, or it failed)")
        if name not in self._fields:
            path = self.base / "runs" / name / "fields.xdmf"
            with meshio.xdmf.TimeSeriesReader(str(path)) as r:
                points, cells = r.read_points_cells()
                times, values, plate = [], {}, None
                for k in range(r.num_steps):
                    t, pd, cd = r.read_data(k)
                    times.append(t)
                    for key, v in pd.items():
                        values.setdefault(key, []).append(np.asarray(v).ravel())
                    if plate is None and "plate" in cd:
                        plate = np.asarray(cd["plate"][0]).ravel()
            quads = cells[0].data
            node_plate = np.full(len(points), -1)
            if plate is not None:
                node_plate[quads.ravel()] = np.repeat(plate, quads.shape[1])
            self._fields[name] = (points, node_plate, np.array(times),
                                  {key: np.array(v) for key, v in values.items()})
        points, node_plate, times, values = self._fields[name]
        return points, node_plate, times, values[array]

    def xy(self, name: str, column: str) -> tuple[np.ndarray, np.ndarray]:
        d = self[name]
        return d["t"], d[column]

    def growth(self, name: str, column: str, t0: float | None = None,
               t1: float | None = None) -> Measure:
        return growth_rate(*self.xy(name, column), t0, t1)

    def mean(self, name: str, column: str, t0: float | None = None) -> Measure:
        return mean(*self.xy(name, column), t0)

    def over(self, name: str, refined: tuple[str, ...],
             measure: Callable[[str], Measure]) -> Measure:
        """``measure`` of run ``name``, its error widened to the largest difference to the
        refined runs that completed."""
        return spread(measure(name), [measure(r) for r in refined if r in self])


def draw(fig: Figure, h: Histories, base: Path) -> str:
    """Write one paper figure; returns a note on what is missing ('' if complete)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    missing = sorted({c.run for _, cs in fig.panels for c in cs if c.run not in h} |
                     {r for r, _ in fig.pictures if r not in h})
    path = base / f"{fig.name}.png"
    if fig.pictures:
        if QUICK:          # the short runs end before the paper's times: take what they wrote
            runs = list(dict.fromkeys(r for r, _ in fig.pictures))
            pics = [(r, float(p.stem[len("picture_t"):]), p) for r in runs
                    for p in sorted((base / "runs" / r).glob("picture_t*.png"))]
        else:
            pics = [(r, t, base / "runs" / r / f"picture_t{t:g}.png") for r, t in fig.pictures]
        pics = [p for p in pics if p[2].is_file()]
        if not pics:
            return f"no pictures ({', '.join(missing) or 'none written'})"
        f, axes = plt.subplots(1, len(pics), figsize=(4.5 * len(pics), 4), squeeze=False)
        for ax, (r, t, p) in zip(axes[0], pics):
            ax.imshow(plt.imread(p))
            ax.set_title(f"{r}, t = {t:g} s", fontsize=9)
            ax.axis("off")
    else:
        f, axes = plt.subplots(len(fig.panels), 1, figsize=(7.5, 2.6 * len(fig.panels)),
                               squeeze=False, sharex=not fig.phase)
        for ax, (ylabel, curves) in zip(axes[:, 0], fig.panels):
            for c in curves:
                if c.run not in h:
                    continue
                t, y = h.xy(c.run, c.column)
                if fig.phase:
                    ax.plot(y, np.gradient(y, t), c.style, lw=0.6, label=c.label)
                    ax.set_xlabel(f"{c.column} (m)")
                    ax.set_ylabel(f"d{c.column}/dt (m/s)")
                else:
                    ax.plot(t, y, c.style, lw=1.0, label=c.label)
                    ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
            if (len(curves) > 1 or fig.phase) and any(c.run in h for c in curves):
                ax.legend(fontsize=8)
        if not fig.phase:
            axes[-1, 0].set_xlabel("t (s)")
    f.suptitle(fig.title + (f"  [missing: {', '.join(missing)}]" if missing else ""), fontsize=10)
    f.tight_layout()
    f.savefig(path, dpi=110)
    plt.close(f)
    return f"missing runs: {', '.join(missing)}" if missing else ""


def check(claim: Claim, h: Histories) -> Outcome:
    try:
        return claim.evaluate(h)
    except KeyError as err:
        return Outcome("n/a", "not evaluated", str(err.args[0]))
    except Exception as err:  # a claim must not stop the others: report it as such
        return Outcome("n/a", "not evaluated", f"{type(err).__name__}: {err}")


def existing(name: str, run: Run, base: Path, quick: bool) -> dict:
    """The record of a run already in ``base`` (``--report-only``), whatever code made it;
    ``current``: its code key is that of the code here."""
    out = base / "runs" / name
    summary = out / "summary.json"
    s = json.loads(summary.read_text()) if summary.is_file() else {}
    stamp = out / "paper_key.txt"
    return {"name": name, "reused": True, "status": s.get("status", "missing summary.json"),
            "returncode": 0, "wall_time_s": s.get("wall_time_s"),
            "current": stamp.is_file() and stamp.read_text() == code_key(name, run, quick)}


def report(base: Path, records: list[dict], outcomes: list[tuple[Claim, Outcome]],
           figures: dict[str, str], wall: float | None, quick: bool,
           partial: bool = False) -> str:
    """docs/paper.md: per claim the paper's words, our number, the verdict and the reason.
    ``wall``: the pipeline's wall time, None for ``--report-only``; ``partial``: the pipeline
    made only some runs (``--only``), so its time is not the whole pipeline's."""
    counts: dict[str, int] = {}
    for _, o in outcomes:
        counts[o.verdict] = counts.get(o.verdict, 0) + 1
    run_walls = [r["wall_time_s"] for r in records if r.get("wall_time_s") is not None]
    made = (f"({sum(not r['reused'] for r in records)} runs made, "
            f"{sum(r['reused'] for r in records)} reused)")
    # the whole pipeline's time is the measurement of the speed aim: only a pipeline that made
    # every run replaces it; a redraw, a partial pipeline or one that reused runs keeps it
    if wall is not None and not partial and not any(r["reused"] for r in records):
        timing = (f"Wall time of the whole pipeline: {wall:.0f} s on {os.cpu_count()} cores "
                  f"{made}.")
    else:
        last = base / "paper.md"
        kept = re.search(r"Wall time of the whole pipeline: [^)]*\)\.",
                         last.read_text() if last.is_file() else "")
        stale = sum(not r.get("current", True) for r in records)  # made here: current
        timing = (f"{kept.group(0)} " if kept else "") + (
                  f"{'A partial pipeline (`--only`)' if partial else 'This pipeline'}: "
                  f"{wall:.0f} s {made}." if wall is not None
                  else f"Report redrawn from the runs already there (`--report-only`): "
                  f"{len(records) - stale} of {len(records)} runs were made by the code here, "
                  f"{stale} by other code. The runs' own wall times add up to "
                  f"{sum(run_walls):.0f} s (longest {max(run_walls, default=0.0):.0f} s).")
    lines = ["# The paper's claims, checked", "",
             "Generated by `make paper" + ("-quick" if quick else "") + "` (scripts/paper.py) "
             "from the runs' probe histories; do not edit by hand.", "",
             timing + " Verdicts: " +
             ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) + ".", "",
             *(["**Quick runs** (each script's `--quick`: coarse meshes, seconds instead of "
                "the paper's durations): this checks the pipeline, the verdicts are not the "
                "paper's.", ""] if quick else []),
             "| claim | where | the paper says | quantity | rftc-fem | verdict |",
             "| --- | --- | --- | --- | --- | --- |"]
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    for c, o in outcomes:
        lines.append(f"| {c.id} | {c.where} | {cell(c.words)} | {cell(c.quantity)} | "
                     f"{cell(o.measure)} | **{o.verdict}**"
                     f"{': ' + cell(o.detail) if o.detail else ''} |")
    nots = [(c, o) for c, o in outcomes if o.verdict != "reproduced"]
    if nots:
        lines += ["", "## Why not", ""]
        for c, o in nots:
            lines.append(f"- **{c.id}** ({o.verdict}): {c.reason or 'not yet investigated'}")
    lines += ["", "## Runs", "",
              "Steps, the cost of a step and its ratio to the floor (one assembly and one LU "
              "per Newton iteration taken) are the run's summary.json (`step_cost`).", "",
              "| run | command | status | wall time (s) | steps | ms/step | step/floor |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in sorted(records, key=lambda r: r["name"]):
        run = RUNS[r["name"]]
        cmd = " ".join([*(f"{k}='{v}'" for k, v in run.env), f"scripts/{run.script}.py",
                        *arguments(r["name"], run, quick)])
        wt = r.get("wall_time_s")
        path = base / "runs" / r["name"] / "summary.json"
        s = json.loads(path.read_text()) if path.is_file() else {}
        cost = s.get("step_cost") or {}
        cells = [f"{wt:.0f}" if wt is not None else "", str(s.get("steps", "")),
                 f"{1e3 * cost['step_s']:.1f}" if cost.get("step_s") else "",
                 f"{cost['floor_ratio']:.2f}" if cost.get("floor_ratio") else ""]
        lines.append(f"| {r['name']} | `{cmd}` | {r['status']}{' (reused)' if r['reused'] else ''} | "
                     + " | ".join(cells) + " |")
    lines += ["", "## Figures", ""]
    for name, note in figures.items():
        lines.append(f"- `{name}.png`" + (f": {note}" if note else ""))
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    global QUICK
    p = cli.parser("Regenerate the paper's figures and check its claims", "paper",
                   run_directory=False)
    p.add_argument("--jobs", type=cli.count, default=os.cpu_count() or 1,
                   help="runs side by side on one machine (under mpirun: one per rank)")
    p.add_argument("--only", nargs="*", default=None,
                   help="only runs whose name starts with one of these (e.g. s61 s72_basic)")
    p.add_argument("--docs", action="store_true",
                   help="also write docs/paper.md (full runs only)")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: draw the figures and check the claims from the runs "
                        "already in --out (the report says which were made by other code)")
    args = cli.parse(p, argv)
    if args.docs and args.quick:
        raise cli.UsageError("--docs takes the full runs; drop --quick")
    QUICK = args.quick
    comm = MPI.COMM_WORLD
    base = args.out.resolve()
    names = [n for n in RUNS if args.only is None or any(n.startswith(o) for o in args.only)]
    start = time.perf_counter()
    if args.report_only:
        records = [existing(n, RUNS[n], base, args.quick) for n in names]
    elif comm.size > 1:                       # groups of one rank, each with its share
        group = comm.Split(color=comm.rank, key=0)
        mine = schedule(names, comm.size)[comm.rank]
        records = [execute(n, RUNS[n], base, args.quick) for n in mine]
        group.Free()
        records = [r for rs in comm.allgather(records) for r in rs]
    else:                                     # a queue, longest first: a free core takes the next
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(execute, n, RUNS[n], base, args.quick)
                       for n in sorted(names, key=lambda n: (-RUNS[n].cost, n))]
            records = [f.result() for f in futures]
    wall = time.perf_counter() - start
    if comm.rank != 0:
        return {"status": "completed"}
    done = {r["name"] for r in records if r["status"] == "completed"}
    h = Histories(base, done)
    figures = {f.name: draw(f, h, base) for f in FIGURES}
    outcomes = [(c, check(c, h)) for c in CLAIMS]
    text = report(base, records, outcomes, figures, None if args.report_only else wall,
                  args.quick, partial=args.only is not None)
    (base / "paper.md").write_text(text)
    (base / "claims.json").write_text(json.dumps(
        [{"id": c.id, "where": c.where, "words": c.words, "quantity": c.quantity,
          "measure": o.measure, "verdict": o.verdict, "detail": o.detail, "reason": c.reason}
         for c, o in outcomes], indent=2) + "\n")
    if args.docs:
        (ROOT / "docs" / "paper.md").write_text(text)
    failed = [r for r in records if r["status"] != "completed"]
    for r in records:
        print(f"{r['name']:28s} {r['status']}{' (reused)' if r['reused'] else ''}")
    unevaluated = [c.id for c, o in outcomes if o.verdict == "not evaluated"]
    drawn = [n for n, note in figures.items() if (base / f"{n}.png").is_file()]
    print(f"paper: {len(records) - len(failed)}/{len(records)} runs completed, "
          f"{len(drawn)}/{len(FIGURES)} figures, {len(CLAIMS) - len(unevaluated)}/{len(CLAIMS)} "
          f"claims evaluated -> {base / 'paper.md'} ({wall:.0f} s)")
    status = "completed"
    if failed:
        status = f"stopped: {len(failed)} runs failed ({', '.join(r['name'] for r in failed)})"
    elif args.only is None and (unevaluated or len(drawn) < len(FIGURES)):
        status = (f"stopped: not evaluated: {', '.join(unevaluated) or '-'}; figures missing: "
                  f"{', '.join(sorted(set(figures) - set(drawn))) or '-'}")
    return {"status": status, "runs": len(records), "failed": len(failed),
            "claims": len(CLAIMS), "unevaluated": unevaluated, "wall_time_s": wall}


if __name__ == "__main__":
    cli.main(main)
