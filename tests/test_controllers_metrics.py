"""Step metrics against responses with known closed-form characteristics."""
import math

import numpy as np
import pytest

from controllers.experiment.metrics import format_table, step_metrics

T = np.linspace(0.0, 10.0, 100001)  # dt = 1e-4: the metrics are read off the grid to ~dt


def test_first_order_response():
    tau, ref = 0.5, 2.0
    y = ref * (1 - np.exp(-T / tau))
    m = step_metrics(T, y, np.full_like(T, 3.0), ref, hold_window=1.0)
    # read off the grid: measured 1.2e-5, 8.8e-5 and 4.9e-5 s off; bound one grid step dt = 1e-4
    # (was 2e-4); the steady-state error measured 1.5e-9 relative (bound 5e-9, was 1e-3)
    assert m["rise_time"] == pytest.approx(tau * math.log(9), abs=1e-4)
    assert m["settling_time"] == pytest.approx(tau * math.log(50), abs=1e-4)
    assert m["settling_time_tol"] == pytest.approx(tau * math.log(ref / 1e-3), abs=1e-4)
    assert m["overshoot"] == 0.0
    assert m["steady_state_error"] == pytest.approx(ref * math.exp(-9.0 / tau), rel=5e-9)
    assert m["peak_torque"] == 3.0


def test_second_order_overshoot_and_negative_step():
    zeta, wn = 0.3, 4.0
    wd = wn * math.sqrt(1 - zeta ** 2)
    y = 1 - np.exp(-zeta * wn * T) * (np.cos(wd * T) + zeta / math.sqrt(1 - zeta ** 2)
                                      * np.sin(wd * T))
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    for sign in (1.0, -1.0):  # a step downwards has the same normalised metrics
        m = step_metrics(T, 0.3 + sign * y, np.zeros_like(T), 0.3 + sign)
        # measured 3.5e-9 relative (the peak read off the grid); bound 3x (was 1e-4)
        assert m["overshoot"] == pytest.approx(expected, rel=1.1e-8)


def test_never_settling_run_gives_nan():
    y = 1 - np.exp(-T / 5.0)  # reaches 86 % by the end
    m = step_metrics(T, y, y, 1.0)
    assert all(math.isnan(m[k]) for k in ("rise_time", "settling_time", "settling_time_tol"))
    with pytest.raises(ValueError):
        step_metrics(T, np.ones_like(T), T, 1.0)


def test_table_lists_every_run_and_column():
    m = step_metrics(T, 1 - np.exp(-T), np.ones_like(T), 1.0)
    m["dev"] = 1.5e-6
    text = format_table([("A", m), ("B", m)], extra={"dev [rad]": "dev"})
    lines = text.splitlines()
    assert len(lines) == 4 and "dev [rad]" in lines[0] and "1.50e-06" in lines[2]
