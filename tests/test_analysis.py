# Measures of probe histories (rftc_fem/analysis.py) on signals with known answers: a
# damped/growing oscillation exp(s t) sin(omega t) on a drifting mean, with noise.
from __future__ import annotations

import numpy as np
import pytest

from rftc_fem import analysis


def _signal(rate: float, noise: float, seed: int = 0):
    t = np.arange(0.0, 100.0, 0.05)
    rng = np.random.default_rng(seed)
    y = (-0.1 + 1e-4 * t + 0.05 * np.exp(rate * t) * np.sin(2 * np.pi * t / 4.5)
         + noise * rng.standard_normal(len(t)))
    return t, y


@pytest.mark.serial
@pytest.mark.parametrize("rate", [2e-3, 0.0, -5e-3])
def test_growth_rate_recovers_the_exponent_within_its_error(rate):
    hits = 0
    for seed in range(20):
        t, y = _signal(rate, 2e-3, seed)
        m = analysis.growth_rate(t, y, 5.0)
        assert m.error > 0
        hits += abs(m.value - rate) <= 2.0 * m.error
    assert hits >= 16          # a 2-sigma interval covers ~95 % of the realisations


@pytest.mark.serial
def test_amplitude_mean_period_and_crossing():
    t, y = _signal(0.0, 0.0)
    c = analysis.cycles(t, y)
    assert c.period == pytest.approx(4.5, rel=1e-3)
    assert analysis.amplitude(t, y).value == pytest.approx(0.05, rel=1e-3)
    assert analysis.mean(t, y, 0, 100).value == pytest.approx(-0.1 + 1e-4 * 50, abs=2e-4)
    ramp = analysis.first_time(t, t * 2.0, 51.0)
    assert ramp.value == pytest.approx(25.5) and ramp.error == pytest.approx(0.025)
    assert not np.isfinite(analysis.first_time(t, y, 1.0).value)


@pytest.mark.serial
def test_periodicity_and_spectrum():
    t = np.arange(0.0, 200.0, 0.05)
    slow = np.sin(2 * np.pi * t / 100.0)
    assert analysis.lag_correlation(t, slow, 100.0, 0.0, 200.0).value == pytest.approx(1.0, abs=1e-6)
    assert analysis.lag_correlation(t, slow, 50.0, 0.0, 200.0).value == pytest.approx(-1.0, abs=1e-6)
    fast = np.cos(2 * np.pi * t / 100.0) + 0.1 * np.cos(2 * np.pi * t / 2.0)  # no trend:
    # the variance share of the fast part is 0.01/(1 + 0.01)
    share = analysis.high_frequency_fraction(t, fast, 0.1).value
    assert share == pytest.approx(0.01 / 1.01, rel=0.05)


@pytest.mark.serial
def test_measure_comparisons_and_spread():
    m = analysis.Measure(1.0, 0.1)
    assert m.exceeds(0.79) and not m.exceeds(0.81) and m.below(1.21) and not m.below(1.19)
    s = analysis.spread(m, [analysis.Measure(1.3), analysis.Measure(0.9)])
    assert s.value == 1.0 and s.error == pytest.approx(np.hypot(0.1, 0.3))
