"""Measures of a probe history, each with its uncertainty: what the paper's claims rest on.

A vibration is measured cycle by cycle: the period from the up-crossings of the signal about
its mean, then in each whole period a least-squares fit y = a + b (t - t_0) + c cos(omega t)
+ d sin(omega t), so a drifting mean and higher modes hardly count. From the cycles:

- ``growth_rate``: slope of log(amplitude) against time, with the standard error of the
  regression slope (the fit uncertainty);
- ``amplitude`` and ``mean``: averages over the cycles with the standard error of the mean;
- ``amplitude_growth``: the growth rate of the cycle amplitudes without error bar (the
  scripts' checks), ``crossing_frequency``: the mean frequency from the up-crossings;
- ``spread``: a discretisation error bar, the largest difference between the value on the
  base run and on refined runs (finer mesh, smaller step).

``Measure.error`` is one standard error; a claim is taken as shown when the value is at least
two errors away from what would contradict it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np


@dataclass(frozen=True)
class Measure:
    """A number and its uncertainty (one standard error, or a spread over runs)."""

    value: float
    error: float = 0.0

    def __str__(self) -> str:
        if not np.isfinite(self.value):
            return "n/a"
        return f"{self.value:.4g} ± {self.error:.2g}" if self.error > 0 else f"{self.value:.4g}"

    def exceeds(self, level: float, sigmas: float = 2.0) -> bool:
        """value > level by more than ``sigmas`` errors."""
        return bool(np.isfinite(self.value) and self.value - sigmas * self.error > level)

    def below(self, level: float, sigmas: float = 2.0) -> bool:
        """value < level by more than ``sigmas`` errors."""
        return bool(np.isfinite(self.value) and self.value + sigmas * self.error < level)

    def with_error(self, extra: float) -> "Measure":
        """The same value with another independent error added in quadrature."""
        return Measure(self.value, float(np.hypot(self.error, extra)))


NAN = Measure(float("nan"), float("nan"))

BETA_L = (1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349)
"""Cantilever eigenvalues beta_i l (cos b cosh b = -1): f_i = (beta_i l)^2 / (2 pi l^2)
sqrt(D / (rho h)) of a clamped-free strip."""


@dataclass(frozen=True)
class Cycles:
    """Cycle-by-cycle fit of a vibration: mid times, amplitudes and means of the cycles."""

    period: float
    times: np.ndarray
    amplitudes: np.ndarray
    means: np.ndarray


def window(t: np.ndarray, y: np.ndarray, t0: float | None = None, t1: float | None = None):
    """The samples with t0 <= t <= t1 (None: open)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    m = np.ones(len(t), dtype=bool)
    if t0 is not None:
        m &= t >= t0
    if t1 is not None:
        m &= t <= t1
    return t[m], y[m]


def cycles(t: np.ndarray, y: np.ndarray, t0: float | None = None,
           t1: float | None = None) -> Cycles | None:
    """Fit the dominant oscillation of y on [t0, t1] cycle by cycle (period from the up-crossings
    of the linearly detrended signal); None with fewer than 3 crossings."""
    t, y = window(t, y, t0, t1)
    if len(t) < 8:
        return None
    s = y - np.polyval(np.polyfit(t, y, 1), t)
    k = np.flatnonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))
    if len(k) < 3:
        return None
    tc = t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])
    period = (tc[-1] - tc[0]) / (len(tc) - 1)
    om = 2.0 * np.pi / period
    times, amps, means = [], [], []
    for start in np.arange(t[0], t[-1] - period + 1e-12 * period, period):
        m = (t >= start) & (t < start + period)
        if m.sum() < 6:
            continue
        A = np.stack([np.ones(m.sum()), t[m] - start, np.cos(om * t[m]), np.sin(om * t[m])],
                     axis=1)
        c = np.linalg.lstsq(A, y[m], rcond=None)[0]
        times.append(start + 0.5 * period)
        amps.append(np.hypot(c[2], c[3]))
        means.append(c[0] + c[1] * 0.5 * period)
    if len(amps) < 2:
        return None
    return Cycles(float(period), np.array(times), np.array(amps), np.array(means))


def _slope(x: np.ndarray, y: np.ndarray) -> Measure:
    """Least-squares slope of y(x) and its standard error."""
    n = len(x)
    if n < 3:
        return NAN
    A = np.stack([np.ones(n), x - x.mean()], axis=1)
    coef, res, *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ coef
    s2 = float(resid @ resid) / (n - 2)
    return Measure(float(coef[1]), float(np.sqrt(s2 / np.sum((x - x.mean()) ** 2))))


def growth_rate(t: np.ndarray, y: np.ndarray, t0: float | None = None,
                t1: float | None = None) -> Measure:
    """d ln(amplitude)/dt of the dominant oscillation on [t0, t1] (1/s), with its fit error."""
    c = cycles(t, y, t0, t1)
    if c is None or np.any(c.amplitudes <= 0):
        return NAN
    return _slope(c.times, np.log(c.amplitudes))


def _mean(v: np.ndarray) -> Measure:
    if len(v) == 0:
        return NAN
    err = float(np.std(v, ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0
    return Measure(float(np.mean(v)), err)


def amplitude(t: np.ndarray, y: np.ndarray, t0: float | None = None,
              t1: float | None = None) -> Measure:
    """Mean cycle amplitude of the dominant oscillation on [t0, t1]."""
    c = cycles(t, y, t0, t1)
    return NAN if c is None else _mean(c.amplitudes)


def mean(t: np.ndarray, y: np.ndarray, t0: float | None = None,
         t1: float | None = None) -> Measure:
    """Mean of y on [t0, t1]: over whole cycles when y vibrates, else the plain time mean."""
    c = cycles(t, y, t0, t1)
    if c is not None:
        return _mean(c.means)
    tw, yw = window(t, y, t0, t1)
    if len(tw) == 0:
        return NAN
    return Measure(float(np.mean(yw)), 0.0)


def peak(t: np.ndarray, y: np.ndarray, t0: float | None = None, t1: float | None = None,
         absolute: bool = True) -> Measure:
    """Largest |y| (or y) on [t0, t1]."""
    _, yw = window(t, y, t0, t1)
    if len(yw) == 0:
        return NAN
    return Measure(float(np.max(np.abs(yw) if absolute else yw)), 0.0)


def minimum(t: np.ndarray, y: np.ndarray, t0: float | None = None,
            t1: float | None = None) -> Measure:
    """Smallest y on [t0, t1]."""
    _, yw = window(t, y, t0, t1)
    return Measure(float(np.min(yw)), 0.0) if len(yw) else NAN


def first_time(t: np.ndarray, y: np.ndarray, level: float, t0: float | None = None) -> Measure:
    """First time after t0 at which y >= level (linear interpolation); error: half the
    sampling interval there. NaN if never."""
    t, y = window(t, y, t0, None)
    k = np.flatnonzero(y >= level)
    if len(k) == 0:
        return NAN
    i = int(k[0])
    if i == 0:
        return Measure(float(t[0]), 0.0)
    ti = t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1])
    return Measure(float(ti), 0.5 * float(t[i] - t[i - 1]))


def lag_correlation(t: np.ndarray, y: np.ndarray, lag: float, t0: float, t1: float) -> Measure:
    """Correlation coefficient of y(t) and y(t + lag) for t, t + lag in [t0, t1] (1: periodic
    with period ``lag``); error 1/sqrt(independent samples ~ cycles of the window)."""
    tw, yw = window(t, y, t0, t1)
    if len(tw) < 4 or tw[-1] - tw[0] <= lag:
        return NAN
    a = yw[tw <= tw[-1] - lag]
    b = np.interp(tw[tw <= tw[-1] - lag] + lag, tw, yw)
    if np.std(a) == 0 or np.std(b) == 0:
        return Measure(0.0, 0.0)
    return Measure(float(np.corrcoef(a, b)[0, 1]), 0.0)


def high_frequency_fraction(t: np.ndarray, y: np.ndarray, f_cut: float, t0: float | None = None,
                            t1: float | None = None) -> Measure:
    """Share of the variance of y on [t0, t1] above frequency f_cut (Hz), from the
    periodogram of the detrended, uniformly resampled signal (Parseval)."""
    tw, yw = window(t, y, t0, t1)
    if len(tw) < 16:
        return NAN
    n = len(tw)
    tu = np.linspace(tw[0], tw[-1], n)
    yu = np.interp(tu, tw, yw)
    yu = yu - np.polyval(np.polyfit(tu, yu, 1), tu)
    p = np.abs(np.fft.rfft(yu)) ** 2
    f = np.fft.rfftfreq(n, tu[1] - tu[0])
    total = p[1:].sum()
    return Measure(float(p[f > f_cut].sum() / total) if total > 0 else 0.0, 0.0)


def spread(base: Measure, refined: Iterable[Measure]) -> Measure:
    """``base`` with the largest difference to the refined runs' values added to its error."""
    diffs = [abs(m.value - base.value) for m in refined if np.isfinite(m.value)]
    return base.with_error(max(diffs, default=0.0))


def amplitude_growth(t: np.ndarray, w: np.ndarray, skip: float = 0.0):
    """(growth rate 1/s, cycle amplitudes, their times, period) of the dominant oscillation.

    The period comes from the up-crossings of w - mean(w) after ``skip`` s; in each whole
    period a least-squares fit w = a + b cos(omega t) + c sin(omega t) gives the amplitude
    sqrt(b^2 + c^2), so a drifting mean and higher modes (which the step-like heating also
    excites) hardly count. Growth rate = slope of log(amplitude) against time.
    """
    keep = t >= skip
    t, w = t[keep], w[keep]
    s = w - w.mean()
    k = np.where((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    if len(k) < 3:
        return float("nan"), np.array([]), np.array([]), float("nan")
    tc = t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])
    period = (tc[-1] - tc[0]) / (len(tc) - 1)
    om = 2.0 * np.pi / period
    amp, ta = [], []
    for t0 in np.arange(t[0], t[-1] - period + 1e-12, period):
        m = (t >= t0) & (t < t0 + period)
        A = np.stack([np.ones(m.sum()), t[m] - t0, np.cos(om * t[m]), np.sin(om * t[m])],
                     axis=1)
        coef = np.linalg.lstsq(A, w[m], rcond=None)[0]
        amp.append(np.hypot(coef[2], coef[3]))
        ta.append(t0 + 0.5 * period)
    amp, ta = np.array(amp), np.array(ta)
    if len(amp) < 2:
        return float("nan"), amp, ta, period
    rate = np.polyfit(ta, np.log(amp), 1)[0]
    return float(rate), amp, ta, float(period)


def crossing_frequency(t: np.ndarray, w: np.ndarray) -> float:
    """Mean frequency from linearly interpolated up-crossings of w - (max + min)/2."""
    s = w - 0.5 * (w.max() + w.min())
    k = np.where((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    if len(k) < 2:
        return float("nan")
    tc = t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])
    return float((len(tc) - 1) / (tc[-1] - tc[0]))
