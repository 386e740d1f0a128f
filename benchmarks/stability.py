"""Numerical-stability stress suite: long runs, fast spins, hard torque steps, any communication step.

    python benchmarks/stability.py             # full suite, ~7 min on 2 shared cores
    python benchmarks/stability.py --quick     # short horizons, coarse mesh, ~1.5 min
    python benchmarks/stability.py --only spin20,swing60    # a subset

Every case runs in a fresh subprocess through the FMU's path, `advance(Mz, H, dt_max)` with the
torque held over each communication step H, and, for the rigid reference, the exact rigid ODE with
the same zero-order-held torque and m, I, ℓ of the same mesh. Measured per case:

* energy balance: max over the run of |E(t) − E(0) − W(t)| / E_scale, E = kinetic + strain +
  gravity, W the work of the drive torque (FEMPendulum tracks it exactly; for the tutorial
  scheme W = Σ Mz·Δθ, its rigid-proxy estimate), E_scale stated per case;
* angular momentum drift |L(t) − L(0)| / |L(0)| (torque-free spins, gravity off);
* Newton failures (a `NewtonFailure` raised, or, for the tutorial scheme, a step whose
  `NewtonMinimization` did not converge and was accepted anyway) and step rejections (halvings);
* max |θ − θ_rigid| where the rigid ODE is the right reference (see each case's note), max |θ|
  for the swings (the energy bounds it by θ0), wall time.

Each case passes when every stated bound holds. Results: benchmarks/results/stability{,_quick}.csv.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, machine_info, peak_rss_mb, run_worker, source_hash, write_csv  # noqa: E402

# FEM settings of the suite: the FMU defaults recommended by work_precision.py (docs/benchmarks.md).
# fmu_pendulum.fidelity holds the FMU's own DEFAULT_DT_MAX / DEFAULT_SCHEME; they are recorded in
# the CSV header so a mismatch is visible.
DT_MAX = 0.04
SCHEME = "suzuki4"
try:
    from fmu_pendulum import fidelity as _fid
    FMU_DEFAULTS = f"{getattr(_fid, 'DEFAULT_SCHEME', '?')}, dt_max {getattr(_fid, 'DEFAULT_DT_MAX', '?')}"
except ImportError:
    FMU_DEFAULTS = "fmu_pendulum.fidelity not importable"

I_NOM = 0.044227  # nominal inertia [kg m²], only to size the spin-up horizon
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


TORQUES = {"zero": lambda t: 0.0, "one": lambda t: 1.0, "steps10": _steps_torque, "sine": _sine}


def cases(quick: bool, tutorial: bool = True, reduced: bool = False):
    """The suite. Each case: physics, initial state, torque, H, dt_max, horizon, bounds."""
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
    if reduced:
        for c in list(out):
            if c["model"] == SCHEME:
                out.append(dict(c, model="reduced", case="reduced_" + c["case"]))
    return out


# ---------------------------------------------------------------------------------- worker
def _model(c, p):
    if c["model"] == "tutorial":
        from fmu_pendulum.tutorial_scheme import TutorialPendulum
        return TutorialPendulum(p, c["theta0"], c["omega0"])
    if c["model"] == "reduced":
        from fmu_pendulum.reduced import ReducedPendulum
        return ReducedPendulum(p, theta0=c["theta0"], omega0=c["omega0"])
    from fmu_pendulum import FEMPendulum, SolverOptions
    return FEMPendulum(p, c["theta0"], c["omega0"], SolverOptions(scheme=c["model"]))


def worker(c: dict) -> dict:
    from fmu_pendulum import NewtonFailure, PendulumParams
    from fmu_pendulum.rigid import RigidPendulum

    p = PendulumParams(maxh=c["maxh"], order=c["order"], gravity=c["gravity"])
    t0 = time.perf_counter()
    m = _model(c, p)
    setup = time.perf_counter() - t0
    rig = RigidPendulum(m.rigid, c["theta0"], c["omega0"])
    torque = TORQUES[c["torque"]]
    H, dt_max = c["H"], c["dt_max"]
    n = int(round(c["t_end"] / H))
    every = max(1, n // SAMPLES)
    has_advance = hasattr(m, "advance")
    tracks_work = has_advance  # FEMPendulum integrates the drive work itself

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
        except NewtonFailure as e:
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
            e_bal = max(e_bal, abs(en["total"] - E0 - work_of()))
            if c.get("check_L"):
                l_drift = max(l_drift, abs(m.angular_momentum() - L0) / abs(L0))
    wall, cpu = time.perf_counter() - t_wall, time.process_time() - t_cpu
    props = m.rigid
    mgl = props.mass * 9.81 * props.l_com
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
        "peak_rss_mb": peak_rss_mb(), "source_hash": source_hash(),
    }


def verdict(c, r):
    """(pass?, reasons) against the case's bounds."""
    why = []
    if r["newton_failures"]:
        why.append(f"{r['newton_failures']} Newton failure(s), first at t={r['first_failure_t']}")
    if not r.get("completed", False):
        why.append(f"stopped at t={r['t_sim']:.3g} s")
    if not r["energy_drift_rel"] <= ENERGY_TOL:
        why.append(f"energy drift {r['energy_drift_rel']:.2e} > {ENERGY_TOL:g}")
    if r["L_drift_rel"] is not None and not r["L_drift_rel"] <= MOMENTUM_TOL:
        why.append(f"L drift {r['L_drift_rel']:.2e} > {MOMENTUM_TOL:g}")
    if c.get("theta_max") is not None and not r["max_abs_theta"] <= c["theta_max"]:
        why.append(f"max|θ| {r['max_abs_theta']:.4f} > {c['theta_max']:.4f}")
    if c.get("theta_rigid_tol") is not None and not r["max_theta_err_rigid"] <= c["theta_rigid_tol"]:
        why.append(f"|θ−θ_rigid| {r['max_theta_err_rigid']:.2e} > {c['theta_rigid_tol']:g}")
    return (not why), "; ".join(why)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="10 %% horizons, coarse mesh")
    ap.add_argument("--only", help="comma-separated case names")
    ap.add_argument("--no-tutorial", action="store_true", help="skip the tutorial-scheme cases")
    ap.add_argument("--rejudge", action="store_true",
                    help="re-apply the bounds to the stored raw results instead of running")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        print(json.dumps(worker(json.loads(a.worker))))
        return
    try:
        from fmu_pendulum.reduced import ReducedPendulum  # noqa: F401
        reduced = True
    except ImportError:
        reduced = False
    cs = cases(a.quick, tutorial=not a.no_tutorial, reduced=reduced)
    if a.only:
        keep = set(a.only.split(","))
        cs = [c for c in cs if c["case"] in keep]
    suffix = ("_quick" if a.quick else "") + ("_subset" if a.only else "")
    raw_path = RESULTS / f"stability{suffix}_raw.json"
    if a.rejudge:  # re-apply the bounds to stored results without re-running
        raw = json.loads(raw_path.read_text())
        info, rows, total = raw["machine"], [], raw["total_wall_s"]
        notes = {c["case"]: c["note"] for c in cases(a.quick, reduced=True)}
        for c, r in raw["pairs"]:
            c = dict(c, note=notes.get(c["case"], c.get("note", "")))
            ok, why = verdict(c, r) if "energy_drift_rel" in r else (False, "worker crashed")
            rows.append(dict(c, **r, passed=ok, why=why))
        return report(rows, info, total, suffix, a)
    info = machine_info()
    t_start = time.perf_counter()
    rows, pairs = [], []
    for i, c in enumerate(cs):
        try:
            r = run_worker(Path(__file__), c)
        except RuntimeError as e:
            r = {"failure": str(e)[-300:], "newton_failures": 1, "t_sim": 0.0}
            rows.append(dict(c, **r, passed=False, why="worker crashed"))
            pairs.append((c, r))
            print(f"[{i + 1}/{len(cs)}] {c['case']}: CRASHED {e}", flush=True)
            continue
        ok, why = verdict(c, r)
        rows.append(dict(c, **r, passed=ok, why=why))
        pairs.append((c, r))
        print(f"[{i + 1}/{len(cs)}] {c['case']} ({c['model']}, H={c['H']:g}, dt_max={c['dt_max']:g}, "
              f"maxh={c['maxh']:g}): {'PASS' if ok else 'FAIL'} {why} | E {r['energy_drift_rel']:.2e} "
              f"L {r['L_drift_rel'] if r['L_drift_rel'] is None else format(r['L_drift_rel'], '.2e')} "
              f"θerr {r['max_theta_err_rigid']:.2e} rej {r['rejections']} wall {r['wall']:.1f} s",
              flush=True)
    total = round(time.perf_counter() - t_start, 1)
    RESULTS.mkdir(parents=True, exist_ok=True)
    raw_path.write_text(json.dumps({"machine": info, "pairs": pairs, "total_wall_s": total}))
    return report(rows, info, total, suffix, a)


def report(rows, info, total, suffix, a):
    header = dict(info)
    header.update({
        "benchmark": "stability stress suite, python benchmarks/stability.py" + (" --quick" if a.quick else ""),
        "fem_settings": f"scheme {SCHEME}, dt_max {DT_MAX} unless the case says otherwise",
        "fmu_fidelity_defaults_at_run_time": FMU_DEFAULTS,
        "energy_bound": f"max |E - E0 - W| / E_scale <= {ENERGY_TOL:g}",
        "momentum_bound": f"max |L - L0| / |L0| <= {MOMENTUM_TOL:g} (free spins)",
        "theta_rigid": "exact rigid ODE with the same zero-order-held torque and the same mesh's m, I, l",
        "total_wall_s": total,
        "model_source_hashes": ",".join(sorted({str(r.get("source_hash", "?")) for r in rows}))
                               + " (sha1 of fmu_pendulum/*.py per worker; one value = no mixed versions; "
                               "? = recorded before the hash was added)",
    })
    cols = ["case", "model", "passed", "why", "maxh", "order", "H", "dt_max", "t_end", "completed", "t_sim",
            "wall", "cpu", "wall_per_sim_s", "energy_scale_J", "energy_drift_rel", "L_drift_rel",
            "newton_failures", "first_failure_t", "rejections", "full_newton_steps", "steps",
            "newton_per_step", "max_theta_err_rigid", "theta_rigid_tol", "max_abs_theta", "t_theta_exceeds_max",
            "theta_end", "theta_rigid_end", "omega_end", "peak_rss_mb", "failure", "note"]
    write_csv(RESULTS / f"stability{suffix}.csv", rows, header, cols)
    md = ["| case | model | H / dt_max [s] | maxh | t [s] | energy drift | L drift | Newton fail. | "
          "rejections | max abs(θ−θ_rigid) [rad] | wall [s] | result |", "|" + "---|" * 12]
    for r in rows:
        ld = r.get("L_drift_rel")
        md.append(f"| {r['case']} | {r['model']} | {r['H']:g} / {r['dt_max']:g} | {r['maxh']:g} | "
                  f"{r.get('t_sim', 0):.3g} | {r.get('energy_drift_rel', float('nan')):.1e} | "
                  f"{'' if ld is None else format(ld, '.1e')} | {r.get('newton_failures', '')} | "
                  f"{r.get('rejections', '')} | {r.get('max_theta_err_rigid', float('nan')):.1e} | "
                  f"{r.get('wall', float('nan')):.0f} | {'pass' if r['passed'] else 'FAIL: ' + r['why']} |")
    (RESULTS / f"stability{suffix}.md").write_text(
        "\n".join(f"<!-- {k}: {v} -->" for k, v in header.items()) + "\n\n" + "\n".join(md) + "\n")
    print("\n".join(md))
    print(f"total {header['total_wall_s']} s")


if __name__ == "__main__":
    main()
