"""Robustness margins of a design's discrete loop, evaluated on a dense frequency grid.

The loops of these designs have a double integrator and the integral action, so they are
conditionally stable (the phase is near −180° below crossover) and the classic margins depend on
which crossing one picks; `control.stability_margins` returned crossings that changed with the
7th digit of the mass here. `margins` therefore reports the distance of the Nyquist curve to −1,
which does not depend on such a choice, beside the smallest phase margin and gain margin.
"""
from __future__ import annotations

import math

import numpy as np


def margins(ctrl, n: int = 20_000) -> dict:
    """Margins of the loop ``ctrl.loop_at_input()`` (broken at the plant input).

    Parameters
    ----------
    ctrl : object
        A design with ``loop_at_input() -> control.StateSpace`` (discrete, negative feedback),
        such as `controllers.design.lqr.LQR` and its subclasses.
    n : int
        Number of frequencies, logarithmic from 1e-3 rad/s to Nyquist.

    Returns
    -------
    dict
        ``stability_margin``: min ``|1 + L|`` [-] (the distance of the Nyquist curve to −1);
        ``phase_margin_deg``: the smallest 180 − ``|∠L|`` over the gain crossovers
        ``|L|`` = 1 [deg]; ``gain_margin_db``: the upper gain margin 20 log10(1/``|L|``) at the
        phase crossovers with ``|L|`` < 1 [dB] (inf if there is none).
    """
    loop = ctrl.loop_at_input()
    w = np.logspace(-3, math.log10(math.pi / loop.dt), n)
    resp = np.asarray(loop(np.exp(1j * w * loop.dt))).reshape(-1)
    mag, ang = np.abs(resp), np.angle(resp)
    cross_g = np.nonzero(np.diff(np.sign(mag - 1.0)))[0]
    pm = [180.0 - abs(math.degrees(ang[i])) for i in cross_g]
    cross_p = np.nonzero((np.diff(np.sign(resp.imag)) != 0) & (resp.real[:-1] < 0))[0]
    gm = [-20.0 * math.log10(mag[i]) for i in cross_p if mag[i] < 1.0]
    return {"gain_margin_db": min(gm) if gm else math.inf,
            "phase_margin_deg": min(pm) if pm else math.inf,
            "stability_margin": float(np.abs(1.0 + resp).min())}
