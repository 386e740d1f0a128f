"""Structural damping (`fmu_pendulum.body.damping`): Kelvin–Voigt on the Green–Lagrange strain
rate, the same β in the full and the reduced model.

Coarse mesh (maxh 0.06) and the soft body (E = 1e8, f1 = 20.7 Hz), gravity off. Measured at the
bounds' writing: the first mode's damping ratio from the logarithmic decrement of a released
first-mode vibration (0.2 mm amplitude, the linear regime; H = 0.0025) is 0.05-0.43 % below ζ₁
in the full model (the damped-transient rule's composition; the midpoint rule alone at
Ω₁ h = 0.32 was 1.2-1.5 % below) and 0.03 % off in the reduced one (its modal flow is exact);
bound 5 %, the issue's. The energy balance E + D − W closes to 2e-11 of m g ℓ (bound 1e-6 m g ℓ,
the issue's).
"""
import math

import numpy as np
import pytest

from fmu_pendulum import FullPendulum, PendulumParams
from fmu_pendulum.full.schemes import (DAMPED_BOUND, DAMPED_MARGIN, UnstableScheme,
                                       amplification, composition, stable_on_damped_body)
from fmu_pendulum.full.options import SolverOptions
from fmu_pendulum.reduced.model import ReducedPendulum
from fmu_pendulum.state_codec import encode_state
from fmu_pendulum.stepping import COMPOSITIONS

SOFT = PendulumParams(E=1e8, gravity=False, maxh=0.06)
H = 0.0025
AMPLITUDE = 2e-4   # [m] of the released first mode: strain energy within 0.1 % of the linear one


def released_first_mode(model):
    """Set the model to its first mode, AMPLITUDE at its largest dof, at rest."""
    if isinstance(model, ReducedPendulum):
        st = model.get_state()
        st.q = st.q.copy()
        st.q[0] = AMPLITUDE / np.max(np.abs(model.modes.Phi[:, 0]))
    else:
        phi = model.modes.Phi[:, 0]
        st = model.state_from_fields(0.0, 0.0, AMPLITUDE / np.max(np.abs(phi)) * phi, 0 * phi,
                                     0.0, 0.0)
    model.set_state(st)


def decay_ratio(model, periods=5.0):
    """The damping ratio of the tip's free vibration (logarithmic decrement of its parabola-
    interpolated peaks) and the worst energy balance |E + D − W − E₀| / (m g₀ ℓ)."""
    released_first_mode(model)
    e0, scale = model.energy()["total"], model.rigid.mass * 9.81 * model.rigid.l_com
    tips, balance = [model.tip_deflection()], 0.0
    for _ in range(int(round(periods / model.modal.f1 / H))):
        model.advance(0.0, H, 0.04)
        e = model.energy()
        balance = max(balance, abs(e["total"] + e["dissipated"] - e["work"] - e0) / scale)
        tips.append(model.tip_deflection())
    y = np.array(tips)
    k = np.array([i for i in range(1, len(y) - 1) if y[i] > y[i - 1] and y[i] >= y[i + 1]])
    a, b, c = y[k - 1], y[k], y[k + 1]
    shift = 0.5 * (a - c) / (a - 2 * b + c)          # parabola through three samples
    peaks, times = b - 0.25 * (a - c) * shift, (k + shift) * H
    rate = -np.polyfit(times, np.log(np.abs(peaks)), 1)[0]     # ζ ω_n = decay rate [1/s]
    wd = 2 * math.pi / np.mean(np.diff(times))                # damped frequency [rad/s]
    return rate / math.hypot(rate, wd), balance


@pytest.mark.parametrize("zeta", [0.01, 0.05, 0.2])
@pytest.mark.parametrize("kind", ["full", "reduced"])
def test_first_mode_decays_with_its_damping_ratio(kind, zeta):
    p = SOFT.with_(damping_ratio=zeta)
    model = FullPendulum(p) if kind == "full" else ReducedPendulum(p)
    assert model.beta == pytest.approx(zeta / (math.pi * model.modal.f1), rel=1e-12)
    measured, balance = decay_ratio(model)
    print(f"{kind} ζ₁ {zeta}: measured {measured:.5f} ({measured / zeta - 1:+.2%}), "
          f"balance {balance:.2e} m g ℓ")
    assert abs(measured / zeta - 1) < 0.05
    assert balance < 1e-6


def test_full_and_reduced_get_the_same_damping():
    full, red = FullPendulum(SOFT.with_(damping_ratio=0.05)), \
        ReducedPendulum(SOFT.with_(damping_ratio=0.05))
    assert full.beta == pytest.approx(red.beta, rel=1e-10)
    assert full.modal.damping_beta == full.beta and red.modal.damping_beta == red.beta


def test_no_damping_is_the_undamped_model():
    """damping_ratio = 0 assembles no viscous term: no β, nothing dissipated, and a released mode
    keeps its amplitude (the golden outputs check the bits)."""
    m = FullPendulum(SOFT)
    assert m.beta == 0.0 and m.elastic.rate == 0.0
    measured, _ = decay_ratio(m, periods=2.0)
    assert abs(measured) < 1e-3 and m.energy()["dissipated"] == 0.0


def test_a_spinning_damped_body_settles_and_dissipates_nothing_more():
    """Frame indifference: a damped body spun at 10 rad/s (gravity off, no torque) rings down to
    its centrifugal stretch; then the dissipation rate is zero and θ̇ stays at ω (which the
    stretch lowered by 0.12 %, the angular momentum being kept), to the scheme's phase error.
    The angular momentum is kept to round-off: measured 1.2e-12 relative at most over 0.6 s with
    the Newton iteration converged to 1e-15 m. The ringing's first 0.12 s take 29 midpoint steps
    per communication step (the damped-transient rule), and each stage leaves a momentum error
    of its Newton tolerance: 1.4e-10 at 1e-13 m."""
    m = FullPendulum(SOFT.with_(damping_ratio=0.2), omega0=10.0,
                     options=SolverOptions(tol_u=1e-15))
    L0 = m.angular_momentum()
    drift, dissipated, theta, omega = 0.0, [], [], []
    for _ in range(60):
        m.advance(0.0, 0.01, 0.04)
        drift = max(drift, abs(m.angular_momentum() - L0) / abs(L0))
        dissipated.append(m.energy()["dissipated"])
        theta.append(m.theta)
        omega.append(m.omega)
    rates = np.diff(dissipated) / 0.01                       # [W]
    spin_energy = 0.5 * L0 * 10.0
    late_rate = (theta[-1] - theta[-11]) / 0.1               # θ̇ over the last 0.1 s
    print(f"momentum drift {drift:.2e}; dissipation rate first {rates[0]:.3e} W, last "
          f"{rates[-1]:.3e} W; ω {omega[-1]:.12f}, θ̇ {late_rate:.12f}")
    assert drift < 1e-11
    assert rates[0] > 1e-6 * spin_energy               # it did ring (the stretch was sudden)
    assert abs(rates[-1]) < 1e-4 * rates[0]            # and is steady now
    assert abs(omega[-1] - omega[-11]) < 1e-6 * omega[-1]     # measured 7e-8
    earlier_rate = (theta[-11] - theta[-21]) / 0.1
    assert abs(late_rate - earlier_rate) < 1e-6 * late_rate   # measured 3e-9
    # θ̇ against ω: the composition's phase error at ω dt = 0.1 (Yoshida's, 6.5e-6 measured)
    assert late_rate == pytest.approx(omega[-1], rel=2e-5)


@pytest.mark.parametrize("scheme", ["em2", "yoshida4", "suzuki4"])
def test_the_compositions_are_stable_below_their_bound_on_every_mode(scheme):
    """The linearized step's amplification over Ω dt from 1e-3 to 1e8 (every mode a mesh can
    have) on the stiffness-proportional line ζ = c Ω dt: ≤ 1 at the c the model allows (margin ×
    bound; for the midpoint rule any c), and for the compositions far above 1 just past the
    backward stage's pole c = |γ|/4, which bounds them."""
    gammas = COMPOSITIONS[scheme]
    xs = np.logspace(-3, 8, 3000)
    c_used = DAMPED_MARGIN * DAMPED_BOUND[scheme] if scheme != "em2" else 100.0
    assert max(amplification(gammas, x, c_used * x) for x in xs) <= 1.0 + 1e-12
    if scheme != "em2":
        pole = min(abs(g) for g in gammas if g < 0) / 4.0
        assert DAMPED_BOUND[scheme] < pole
        assert max(amplification(gammas, x, 1.01 * pole * x) for x in xs) > 10.0


def test_the_model_never_takes_an_unstable_composition():
    """On the damped very soft body at 20 % (β = 9.8e-3 s) scheme auto falls back from Suzuki
    and Yoshida to the midpoint rule at the steps where they would amplify; an explicit
    yoshida4 there is refused with the reason, and a step of it leaves the state unchanged."""
    p = PendulumParams(E=1e7, maxh=0.06, damping_ratio=0.2)
    m = FullPendulum(p, theta0=1.0)
    for dt in (0.04, 0.01, 0.0017, 1e-4):
        gammas = composition("auto", m.rigid, 1.0, 3.0, 0.0, dt, True, m.beta)
        scheme = next(k for k, v in COMPOSITIONS.items() if v == gammas)
        assert stable_on_damped_body(scheme, m.beta, dt), (dt, scheme)
    with pytest.raises(UnstableScheme, match="unstable on this damped body"):
        composition("yoshida4", m.rigid, 1.0, 3.0, 0.0, 0.01, False, m.beta)
    explicit = FullPendulum(p, theta0=1.0, options=SolverOptions(scheme="yoshida4"), mesh=m.mesh)
    before = encode_state(explicit.get_state())
    with pytest.raises(UnstableScheme):
        explicit.advance(0.0, 0.01, 0.04)
    assert encode_state(explicit.get_state()) == before


def test_a_damped_release_keeps_the_discrete_energy_balance():
    """E + D − W over a damped soft body's swing from π/2 (gravity, 0.5 s at the defaults): the
    energy the Newton iterates leave enters the balance once per stage, so a damped body stops
    at TOL_ENERGY_DAMPED (full/newton.py). Measured 1.6e-8 of m g ℓ; 1.6e-6 at the undamped
    bodies' TOL_ENERGY, above the 1e-6 the damped stress cases must keep."""
    m = FullPendulum(PendulumParams(E=1e8, damping_ratio=0.05, maxh=0.06), theta0=math.pi / 2)
    e0, worst = m.energy()["total"], 0.0
    for _ in range(50):
        m.advance(0.0, 0.01, 0.04)
        e = m.energy()
        worst = max(worst, abs(e["total"] + e["dissipated"] - e["work"] - e0) / m.mgl)
    assert e["dissipated"] / m.mgl > 1e3 * worst   # the balance is not trivially met
    assert worst < 1e-7
