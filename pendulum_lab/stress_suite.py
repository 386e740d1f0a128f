"""The stability stress suite's cases, their runner and their bounds (benchmarks/stability.py runs
them all; tests/test_stability_quick.py runs the cheap ones).

Every case runs `advance(Mz, H, dt_max)` with the torque held over each communication step H
and, for the rigid reference, the exact rigid ODE with the same zero-order-held torque and m, I, ℓ
of the same mesh. Measured per case: the energy balance max |E(t) − E(0) − W(t)| / E_scale
(E = kinetic + strain + gravity, W the drive's work), the angular momentum drift of torque-free
spins, step failures and rejections, max |θ − θ_rigid|, max |θ|, wall time.
"""
from __future__ import annotations

import functools
import math
import time

from fmu_pendulum import FullPendulum, PendulumParams, SolverOptions, StepFailure
from fmu_pendulum.fidelity import DEFAULT_DT_MAX
from fmu_pendulum.body.geometry import make_mesh
from fmu_pendulum.reduced.model import ReducedPendulum
from fmu_pendulum.params import G_EARTH
from fmu_pendulum.rigid import RigidPendulum, RigidProperties

from .scenes import BODIES, DAMPED_BODIES, DAMPED_TORQUE, scaled_square_wave, square_wave
from .tutorial_scheme import TutorialPendulum

# FEM settings of the suite: the FMU's default internal step; suzuki4 is the composition the
# FMU's "auto" scheme takes at that step, named explicitly so that cases with a shorter dt_max
# keep it too
DT_MAX = DEFAULT_DT_MAX
SCHEME = "suzuki4"


@functools.lru_cache(maxsize=None)
def nominal_inertia() -> float:
    """Inertia of the default mesh [kg m²], only to size the spin-up horizons."""
    p = PendulumParams()
    return RigidProperties.from_mesh(make_mesh(p), p).inertia


TWO_PI = 2 * math.pi

# bounds, with why
ENERGY_TOL = 1e-4       # energy-momentum sub-steps conserve E to the Newton tolerance: 1e-4 is
                        # far above that and far below anything visible in θ
MOMENTUM_TOL = 1e-6     # each sub-step conserves L exactly up to the Newton tolerance
SAMPLES = 3000          # energy/θ samples per run at most (Integrate of the strain costs ~1 ms)


def _steps_torque(t):
    """±10 N m, switching sign every 0.1 s (first +10)."""
    return 10.0 if int(math.floor(t / 0.1 + 1e-9)) % 2 == 0 else -10.0


def _sine(t):
    return 0.3 * math.sin(2 * math.pi * t)


TORQUES = {"zero": lambda t: 0.0, "one": lambda t: 1.0, "steps10": _steps_torque, "sine": _sine,
           "square2": square_wave,
           **{f"square_{b}": scaled_square_wave(a) for b, a in DAMPED_TORQUE.items()}}
FLEX_ENERGY_TOL = 1e-5   # energy balance of the flexible scenes, of m g ℓ
DAMPED_ENERGY_TOL = 1e-6  # E + D − W of the damped bodies, of m g ℓ


def cases(quick: bool, tutorial: bool = True, reduced: bool = False):
    """The suite. Each case: physics, initial state, torque, H, dt_max, horizon, bounds."""
    I_NOM = nominal_inertia()
    fem = {"model": SCHEME, "dt_max": DT_MAX, "maxh": 0.03, "order": 2}
    coarse = dict(fem, maxh=0.06)
    q = 0.1 if quick else 1.0     # quick: 10 % of every horizon, coarse mesh everywhere
    if quick:
        fem = coarse
    out = [
        dict(fem, case="swing60", gravity=True, theta0=math.pi / 2, omega0=0.0, torque="zero",
             H=DT_MAX, t_end=60.0 * q, e_scale="mgl", theta_max=math.pi / 2 + 1e-3,
             theta_rigid_tol=1e-2,
             note="released from horizontal, ~35 periods; the converged FEM and the rigid ODE differ "
                  "by ~1e-5 rad per second (elastic), so |θ−θ_rigid| is the integrator's phase "
                  "error, bounded by 1e-2 rad (visible on a plot above that)"),
        dict(coarse, case="swing60_dt0.02", gravity=True, theta0=math.pi / 2, omega0=0.0,
             torque="zero", H=0.02, dt_max=0.02, t_end=60.0 * q, e_scale="mgl",
             theta_max=math.pi / 2 + 1e-3, theta_rigid_tol=1e-2,
             note="the same at dt 0.02 on maxh 0.06 (θ is mesh-insensitive, work_precision): the "
                  "phase error falls like dt⁴"),
        dict(coarse, case="spin20", gravity=False, theta0=0.0, omega0=20.0, torque="zero",
             H=0.01, dt_max=0.01, t_end=100 * TWO_PI / 20 * q, e_scale="kin0",
             theta_rigid_tol=5e-3, check_L=True,
             note="100 revolutions, maxh 0.06 (long case), ω·dt = 0.2; θ_rigid = ω0 t; the "
                  "centrifugal stretch (ΔI/I ≈ 1.4e-6) alone shifts θ by ~1e-3 rad"),
        dict(coarse, case="spin100", gravity=False, theta0=0.0, omega0=100.0, torque="zero",
             H=0.002, dt_max=0.002, t_end=100 * TWO_PI / 100 * q, e_scale="kin0",
             theta_rigid_tol=None, check_L=True,
             note="100 revolutions, maxh 0.06, ω·dt = 0.2; θ − ω0 t reported, not bounded: the "
                  "centrifugal stretch (ΔI/I ≈ 3.5e-5) is physics and shifts θ by ~2e-2 rad"),
        dict(coarse, case="spin100_dtmax", gravity=False, theta0=0.0, omega0=100.0, torque="zero",
             H=DT_MAX, t_end=100 * TWO_PI / 100 * q, e_scale="kin0", theta_rigid_tol=None,
             check_L=True,
             note=f"same spin at the default dt_max {DT_MAX} (ω·dt_max = {100 * DT_MAX:g} rad): "
                  "advance() caps the turn per internal step (dtheta_max 0.2 rad since 6e97c06), "
                  "so θ − ω0 t is the same physical stretch as in spin100; not bounded"),
        dict(fem, case="spinup50", gravity=False, theta0=0.0, omega0=0.0, torque="one",
             H=DT_MAX, t_end=50 * I_NOM / 1.0 * q ** 0.5, e_scale="kin_end",
             theta_rigid_tol=1e-3,
             note="1 N m from rest to 50 rad/s (2.2 s); energy balance E − E0 − W; advance() "
                  "subdivides as ω grows (≤ 0.2 rad per internal step)"),
        dict(fem, case="torque_steps10", gravity=True, theta0=0.0, omega0=0.0, torque="steps10",
             H=0.1, t_end=2.0 * q ** 0.5, e_scale="kin_max", theta_rigid_tol=1e-3,
             note="±10 N m switching every 0.1 s (= H), α = ±226 rad/s², ω up to 21 rad/s; "
                  "energy balance"),
    ]
    # the two fast driven cases again with an internal step resolving the motion (ω·dt ≤ 0.2):
    # at the default dt_max the rotation per step reaches 1-2 rad and θ loses accuracy (not
    # stability); these show the bound is met once dt_max follows the speed
    out += [
        dict(fem, case="spinup50_dt0.004", gravity=False, theta0=0.0, omega0=0.0, torque="one",
             H=0.004, dt_max=0.004, t_end=50 * I_NOM / 1.0 * q ** 0.5, e_scale="kin_end",
             theta_rigid_tol=1e-3, note="spin-up with dt_max 0.004 (ω·dt ≤ 0.2)"),
        dict(fem, case="torque_steps10_dt0.01", gravity=True, theta0=0.0, omega0=0.0,
             torque="steps10", H=0.1, dt_max=0.01, t_end=2.0 * q ** 0.5, e_scale="kin_max",
             theta_rigid_tol=1e-3, note="torque steps with dt_max 0.01 (ω·dt ≤ 0.23)"),
    ]
    for H in (1e-4, 1e-3, 1e-2, 0.05, 0.1):
        t_end = 0.1 if H < 1e-3 else 1.0
        out.append(dict(fem, case=f"comm_H{H:g}", gravity=True, theta0=0.0, omega0=0.0,
                        torque="sine", H=H, t_end=t_end * (0.5 if quick else 1.0),
                        e_scale="mgl", theta_rigid_tol=1e-4,
                        note=f"sine torque 0.3 sin 2πt with gravity through advance(Mz, H={H:g}, "
                             f"dt_max={DT_MAX:g}): internal step min(H, dt_max)"))
    if tutorial:
        tut = {"model": "tutorial", "maxh": 0.03, "order": 2}
        tc = dict(tut, maxh=0.06)
        out += [
            dict(tut if not quick else tc, case="tutorial_swing_horizontal", gravity=True,
                 theta0=math.pi / 2, omega0=0.0, torque="zero", H=0.01, dt_max=0.01,
                 t_end=3.0, e_scale="mgl", theta_max=math.pi / 2 + 1e-3, theta_rigid_tol=1e-2,
                 note="the tutorial's scheme at dt 0.01 on the default mesh, 3 s (issue 2: Newton "
                      "fails at t ≈ 2.2 s and θ jumps past π/2)"),
            dict(tc, case="tutorial_spin20", gravity=False, theta0=0.0, omega0=20.0,
                 torque="zero", H=0.01, dt_max=0.01, t_end=2.0 * (0.5 if quick else 1.0),
                 e_scale="kin0", theta_rigid_tol=5e-3, check_L=True,
                 note="tutorial scheme, maxh 0.06, 2 s only (cost)"),
            dict(tc, case="tutorial_spinup50", gravity=False, theta0=0.0, omega0=0.0,
                 torque="one", H=0.01, dt_max=0.01, t_end=50 * I_NOM * q ** 0.5,
                 e_scale="kin_end", theta_rigid_tol=1e-3,
                 note="tutorial scheme, maxh 0.06; its half-step lag grows like α dt t/2"),
            dict(tc, case="tutorial_torque_steps10", gravity=True, theta0=0.0, omega0=0.0,
                 torque="steps10", H=0.1, dt_max=0.01, t_end=2.0 * q ** 0.5, e_scale="kin_max",
                 theta_rigid_tol=1e-3, note="tutorial scheme, maxh 0.06, internal dt 0.01"),
        ]
    out += flex_cases(fem, q)
    if reduced:
        for c in list(out):
            if c["model"] == SCHEME:
                out.append(dict(c, model="reduced", case="reduced_" + c["case"]))
    return out


# ---------------------------------------------------------------------------------- worker
def _model(c, p):
    if c["model"] == "tutorial":
        return TutorialPendulum(p, c["theta0"], c["omega0"])
    if c["model"] == "reduced":
        return ReducedPendulum(p, theta0=c["theta0"], omega0=c["omega0"])
    scheme = "auto" if c["model"] == "auto_scheme" else c["model"]
    return FullPendulum(p, c["theta0"], c["omega0"], SolverOptions(scheme=scheme))


def run_case(c: dict) -> dict:
    p = PendulumParams(maxh=c["maxh"], order=c["order"], gravity=c["gravity"],
                       **c.get("params", {}))
    t0 = time.perf_counter()
    m = _model(c, p)
    setup = time.perf_counter() - t0
    rig = RigidPendulum(m.rigid, c["theta0"], c["omega0"])
    torque = TORQUES[c["torque"]]
    H, dt_max = c["H"], c["dt_max"]
    n = int(round(c["t_end"] / H))
    every = max(1, n // SAMPLES)
    has_advance = hasattr(m, "advance")
    tracks_work = has_advance  # FullPendulum integrates the drive work itself

    def work_of():
        return m.energy().get("work", 0.0) if tracks_work else w_est

    E0 = m.energy()["total"]
    L0 = m.angular_momentum()
    w_est = 0.0
    e_bal = l_drift = th_err = th_abs = 0.0
    kin_max = m.energy()["kinetic"]
    failure = ""
    t_fail = t_exceed = None
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    k_done = 0
    for k in range(n):
        t = k * H
        Mz = torque(t)
        th_before = m.theta
        try:
            if has_advance:
                m.advance(Mz, H, dt_max)
            else:
                s = max(1, math.ceil(H / dt_max - 1e-9))
                for _ in range(s):
                    m.step(Mz, H / s)
        except StepFailure as e:
            failure, t_fail = str(e)[:200], t
            break
        rig.step(Mz, H)
        w_est += Mz * (m.theta - th_before)
        k_done = k + 1
        if not math.isfinite(m.theta):
            failure, t_fail = "non-finite θ", (k + 1) * H
            break
        th_err = max(th_err, abs(m.theta - rig.theta))
        th_abs = max(th_abs, abs(m.theta))
        if t_exceed is None and c.get("theta_max") is not None and abs(m.theta) > c["theta_max"]:
            t_exceed = (k + 1) * H
        if (k + 1) % every == 0 or k == n - 1:
            en = m.energy()
            kin_max = max(kin_max, en["kinetic"])
            e_bal = max(e_bal, abs(en["total"] + en.get("dissipated", 0.0) - E0 - work_of()))
            if c.get("check_L"):
                l_drift = max(l_drift, abs(m.angular_momentum() - L0) / abs(L0))
    wall, cpu = time.perf_counter() - t_wall, time.process_time() - t_cpu
    props = m.rigid
    mgl = props.mass * G_EARTH * props.l_com
    e_end = m.energy()
    scale = {"mgl": mgl, "kin0": 0.5 * props.inertia * c["omega0"] ** 2,
             "kin_end": e_end["kinetic"], "kin_max": kin_max}[c["e_scale"]]
    st = dict(m.stats)
    tut_fail = st.get("newton_failures", 0)
    if t_fail is None and st.get("first_failure_t") is not None:
        t_fail = st["first_failure_t"]
    return {
        "completed": k_done == n, "t_sim": k_done * H, "wall": wall, "cpu": cpu, "setup": setup,
        "wall_per_sim_s": wall / max(k_done * H, 1e-12),
        "energy_scale_J": scale, "energy_drift_rel": e_bal / scale,
        "L_drift_rel": l_drift if c.get("check_L") else None,
        "newton_failures": (1 if failure else 0) + tut_fail, "first_failure_t": t_fail,
        "failure": failure, "rejections": st.get("rejections", 0),
        "full_newton_steps": st.get("full_newton_steps", 0),
        "steps": st.get("steps", 0), "newton_per_step": st.get("newton_iterations", 0) / max(1, st["steps"]),
        "max_theta_err_rigid": th_err, "max_abs_theta": th_abs, "t_theta_exceeds_max": t_exceed,
        "theta_end": m.theta, "theta_rigid_end": rig.theta, "omega_end": m.omega,
    }


def verdict(c, r):
    """(pass?, reasons) against the case's bounds."""
    why = []
    if r["newton_failures"]:
        why.append(f"{r['newton_failures']} Newton failure(s), first at t={r['first_failure_t']}")
    if not r.get("completed", False):
        why.append(f"stopped at t={r['t_sim']:.3g} s")
    tol = c.get("energy_tol", ENERGY_TOL)
    if not r["energy_drift_rel"] <= tol:
        why.append(f"energy drift {r['energy_drift_rel']:.2e} > {tol:g}")
    if c.get("no_rejections") and r.get("rejections", 0):
        why.append(f"{r['rejections']} rejected step(s)")
    if r["L_drift_rel"] is not None and not r["L_drift_rel"] <= MOMENTUM_TOL:
        why.append(f"L drift {r['L_drift_rel']:.2e} > {MOMENTUM_TOL:g}")
    if c.get("theta_max") is not None and not r["max_abs_theta"] <= c["theta_max"]:
        why.append(f"max|θ| {r['max_abs_theta']:.4f} > {c['theta_max']:.4f}")
    if c.get("theta_rigid_tol") is not None and not r["max_theta_err_rigid"] <= c["theta_rigid_tol"]:
        why.append(f"|θ−θ_rigid| {r['max_theta_err_rigid']:.2e} > {c['theta_rigid_tol']:g}")
    return (not why), "; ".join(why)


def flex_cases(fem: dict, q: float) -> list[dict]:
    """The flexible bodies of issue 10 (pendulum_lab.scenes.BODIES), released from π/2 and driven
    by the ±2 N m square wave from rest, at H = 0.01 and the FMU's dt_max, on the body's default
    mesh; bound: energy balance ≤ FLEX_ENERGY_TOL of m g ℓ, no failed or rejected step."""
    out = []
    for name, (over, t_end) in BODIES.items():
        if name == "steel":
            continue
        base = dict(fem, model="auto_scheme", maxh=0.03, params=over, gravity=True, omega0=0.0,
                    H=0.01, dt_max=DT_MAX, t_end=t_end * max(q, 0.25), e_scale="mgl",
                    theta_rigid_tol=None, energy_tol=FLEX_ENERGY_TOL, no_rejections=True)
        out.append(dict(base, case=f"flex_{name}", theta0=math.pi / 2, torque="zero",
                        note=f"{name} ({over}) released from horizontal"))
        out.append(dict(base, case=f"flex_{name}_torque", theta0=0.0, torque="square2",
                        note=f"{name} ({over}) under ±2 N m at 1 Hz from rest"))
    return out + damped_cases(fem, q)


def damped_cases(fem: dict, q: float) -> list[dict]:
    """The damped bodies (pendulum_lab.scenes.DAMPED_BODIES) released from π/2 and under their
    square wave, as `flex_cases`; bound: E + D − W within DAMPED_ENERGY_TOL of m g ℓ."""
    out = []
    for name, over in DAMPED_BODIES.items():
        base = dict(fem, model="auto_scheme", maxh=0.03, params=over, gravity=True, omega0=0.0,
                    H=0.01, dt_max=DT_MAX, t_end=BODIES[name][1] * max(q, 0.25), e_scale="mgl",
                    theta_rigid_tol=None, energy_tol=DAMPED_ENERGY_TOL, no_rejections=True)
        out.append(dict(base, case=f"damped_{name}", theta0=math.pi / 2, torque="zero",
                        note=f"{name} ({over}) released from horizontal"))
        out.append(dict(base, case=f"damped_{name}_torque", theta0=0.0, torque=f"square_{name}",
                        note=f"{name} ({over}) under ±{DAMPED_TORQUE[name]:g} N m at 1 Hz"))
    return out
