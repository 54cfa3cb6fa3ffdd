# The linear buckling analysis of scripts/root_buckling.py against the closed form of a
# simply supported square plate whose edges cannot move in-plane, heated uniformly: the
# pre-buckling state is flat with sigma = -E alpha T0/(1 - nu) in both directions, and the
# (1, 1) mode buckles at sigma_cr = 2 pi^2 D/(a^2 h), i.e.
#     T_cr = pi^2 h^2 / (6 (1 + nu) a^2 alpha)       (5.50 K for a = 1 m, h = 0.01 m)
from __future__ import annotations

import numpy as np
import pytest

from conftest import load_script


@pytest.mark.serial
def test_simply_supported_square_buckles_at_the_closed_form():
    rb = load_script("root_buckling")
    a = 1.0
    on_x = lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], a)  # noqa: E731
    on_y = lambda x: np.isclose(x[1], 0.0) | np.isclose(x[1], a)  # noqa: E731
    T_cr, _ = rb.critical_temperature(a, a, 8, 8, [(on_x, ("r", "r_y")), (on_y, ("r", "r_x"))])
    exact = np.pi ** 2 * rb.H ** 2 / (6 * (1 + rb.NU) * a ** 2 * rb.ALPHA)
    assert T_cr == pytest.approx(exact, rel=5e-3)
