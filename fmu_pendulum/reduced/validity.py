"""The validated range of the reduced model: how far the linear floating frame may be trusted.

The model linearizes the body-frame elasticity; its measured θ error grows with the deflection
ratio ε (static deflection under gravity + ω² × centrifugal + W_DRIVE |Mz| × drive deflection, per
body length) and with ω/Ω₁ (the guide's page on fidelities; benchmarks/results/reduced_flex.md). A
body whose static deflection under gravity exceeds MAX_STATIC_DEFLECTION of its length is refused
at construction (`TooSoftForReduced`), and steps beyond DEFLECTION_LIMIT or MAX_SPIN_FRACTION Ω₁
are refused (`model.ReducedPendulum`).
"""
from __future__ import annotations

import math

import numpy as np

MAX_SPIN_FRACTION = 0.5       # |ω|/Ω₁ above which steps are refused (beyond the measured range)
MAX_STATIC_DEFLECTION = 0.05  # static deflection under gravity / body length refused at init
# deflection ratio ε beyond which steps are refused (benchmarks/results/reduced_flex.md): the
# measured θ error per simulated second is ≈ 2e-5 (ε/1.5e-3)^1.4 rad for gravity/centrifugal
# deflection and reaches 1e-4 rad at a drive deflection of 3.0e-3, hence the limit and the weight
# 4e-3/3.0e-3 of the drive deflection
DEFLECTION_LIMIT = 4e-3
W_DRIVE = 1.35  # weight of the drive deflection in ε (it bends the rod at the hinge)
# the measured law, charged by `ReducedPendulum.error_estimate` for every step: the θ error per
# simulated second at the deflection ratio ε
ERROR_RATE_AT = (2e-5, 1.5e-3, 1.4)    # (rate [rad/s], ε, exponent): rate (ε / ε_ref)^exponent


def error_rate(eps: float) -> float:
    """The reduced model's θ error per simulated second at the deflection ratio ε [rad/s]
    (ERROR_RATE_AT, the measured law)."""
    rate, ref, power = ERROR_RATE_AT
    return rate * (max(eps, 0.0) / ref) ** power


class TooSoftForReduced(ValueError):
    """The body's linear static deflection (`ratio` of its length) is beyond this model.

    Parameters
    ----------
    ratio : float
        Static deflection under gravity over the body length [-].
    message : str
        The reason, for the user.
    """

    def __init__(self, ratio: float, message: str):
        super().__init__(message)
        self.ratio = ratio


class ValidityRange:
    """The validated range of `model.ReducedPendulum` (module docstring); the model provides
    `_u_pre`, `_defl_c`, `_defl_t`, `_Om`, `_Om1` (Ω₁ as a float), `_Mz` (the held torque),
    `omega`, `p`,
    `deflection_limit` and `spin_fraction`."""

    def _check_static_deflection(self, ns: int):
        """static_deflection [m]: the largest nodal displacement of the linear static response to
        gravity, hanging or horizontal (0 with gravity off); ValueError when it exceeds
        MAX_STATIC_DEFLECTION of the body length l_center + r_head: the linear elasticity this
        model rests on no longer holds."""
        u = self._u_pre[:, 1:]
        self.static_deflection = float(np.max(np.hypot(u[:ns], u[ns:]))) if u.size else 0.0
        length = self.p.l_center + self.p.r_head
        self.static_deflection_ratio = self.static_deflection / length
        if not self.static_deflection_ratio <= MAX_STATIC_DEFLECTION:
            raise TooSoftForReduced(
                self.static_deflection_ratio,
                f"the body is too soft for the reduced (linear floating-frame) model: its static "
                f"deflection under gravity would be {self.static_deflection:.3g} m, "
                f"{100 * self.static_deflection_ratio:.3g} % of its length {length:.3g} m "
                f"(limit {100 * MAX_STATIC_DEFLECTION:.3g} %, beyond linear elasticity); "
                f"use fidelity full")

    def deflection_ratio(self, omega: float | None = None, Mz: float | None = None) -> float:
        """ε = (static deflection under gravity + ω² × centrifugal + W_DRIVE |Mz| × drive
        deflection per unit load) / body length [-]: the size of the body-frame deformation this
        model linearizes, at the current ω [rad/s] and held torque [N m] by default."""
        om = self.omega if omega is None else omega
        mz = self._Mz if Mz is None else Mz
        return self.static_deflection_ratio + om * om * self._defl_c \
            + W_DRIVE * abs(mz) * self._defl_t

    @property
    def spin_limit(self) -> float:
        """The spin rate [rad/s] at which ε reaches `deflection_limit` with no torque (capped at
        `spin_fraction` Ω₁): the largest |ω| this model accepts."""
        room = max(0.0, self.deflection_limit - self.static_deflection_ratio)
        return min(math.sqrt(room / self._defl_c), self.spin_fraction * self._Om[0])

    def validity_margin(self, omega: float | None = None, Mz: float | None = None) -> float:
        """1 − ε/deflection_limit and 1 − |ω|/spin_limit, the smaller: > 0 inside the validated
        range, 0 at its edge (where the step is refused)."""
        om = self.omega if omega is None else omega
        return self.margin_and_ratio(om, self._Mz if Mz is None else Mz)[0]

    def margin_and_ratio(self, omega: float, Mz: float) -> tuple:
        """(`validity_margin`, `deflection_ratio`) at the spin rate omega [rad/s] and torque Mz
        [N m], for a caller that needs both (every step does)."""
        eps = self.static_deflection_ratio + omega * omega * self._defl_c \
            + W_DRIVE * abs(Mz) * self._defl_t       # deflection_ratio, inline
        return (min(1.0 - eps / self.deflection_limit,
                    1.0 - abs(omega) / (self.spin_fraction * self._Om1)), eps)
