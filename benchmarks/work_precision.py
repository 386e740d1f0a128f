"""Work-precision benchmark: error of θ and ω against cost, per integrator, step, mesh, baseline.

    python benchmarks/work_precision.py            # full sweep, ~10 min on 2 shared cores
    python benchmarks/work_precision.py --quick    # coarse mesh, few configurations, ~1 min

Every configuration (model, internal step dt, mesh size maxh, order) runs in a FRESH subprocess
(peak memory = its ru_maxrss) through the four scenes: "torque" (0.2 N m, no gravity, 1 s) and
"swing" (θ0 = 1 rad, gravity, 1 s) stepped with `step(Mz, dt)`; "sine_gravity" (0.3 sin 2πt N m,
gravity, 2 s, the torque sampled and held at a communication step of 0.1 s) and "pid" (closed
loop at a communication step of 0.05 s, set-point 1 rad, gravity, 2 s; see
`closed_loop_controller`) driven through `advance(Mz, H, dt)` as an FMU master would, so for
these two dt acts as dt_max (⌈H/dt⌉ equal internal steps) and every configuration sees the same
input. Errors are max over the horizon of |θ − θ_ref| and |ω − ω_ref|:
against the finest FEM run (suzuki4, dt 0.0025, default mesh; its convergence is checked against
suzuki4 dt 0.005) on the common output times, and against the rigid ODE with m, I, ℓ of the
run's own mesh. A coarse-mesh run's error against the fine-mesh reference therefore includes the
change of m, I, ℓ with the mesh: that is the error a user of the coarse mesh sees.

Cost: wall seconds of time stepping per simulated second (setup excluded, reported apart),
Newton iterations per step of dt, peak RSS. Wall times are noisy on a shared machine; the
tutorial baseline runs in the same invocation so the ratio is fair.

Outputs: benchmarks/results/work_precision{,_quick}.csv/.png/.md.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (RESULTS, parse_or_work, peak_rss_mb, read_json, restamp,  # noqa: E402
                    result_header, run_worker, save_png, seal, source_hash, write_csv,
                    write_json, write_md)
from fmu_pendulum import fidelity  # noqa: E402
from fmu_pendulum.params import PendulumParams  # noqa: E402

SCENE_NAMES = ("torque", "swing", "sine_gravity", "pid")
OUTPUTS = ("work_precision*.csv", "work_precision*.md", "work_precision*.png",
           "work_precision*_raw.json.gz")
PID_H = 0.01        # communication step of the closed-loop scene [s], as the experiment's default
PID_T_END = 2.0     # [s]
PID_SETPOINT = math.pi / 2  # [rad], as the experiment's default
SINE_H = 0.1        # the sine torque is sampled and held at this communication step [s]: every
                    # configuration sees the same input, so only the integration error differs
THETA_TOL = 1e-4    # acceptance: θ error on every scene at the default [rad]
FEM_SCHEMES = ("em2", "yoshida4", "suzuki4", "auto")  # full model, SolverOptions(scheme=...)
REF = {"model": "suzuki4", "dt": 0.0025, "maxh": 0.03, "order": 2}
REF_CHECK = {"model": "suzuki4", "dt": 0.005, "maxh": 0.03, "order": 2}


# ---------------------------------------------------------------------------------- scenes
def closed_loop_controller():
    """Fresh controller law (θ, ω, t) -> Mz for the closed-loop scene.

    The project's closed-loop experiment design (`controllers.design.defaults.make_controller`):
    `controllers.design.pid.PID`, gains by pole placement from the torque budget, saturation
    3·m g ℓ, set-point π/2 from rest, sampled at the communication step PID_H. The design uses
    the nominal plant constants of the default mesh for every configuration, as a user's
    controller would, so only the plant model differs between runs.
    """
    from controllers.design.defaults import make_controller, saturation_limit
    ctrl, _ = make_controller("pid", NOMINAL, 0.0, PID_SETPOINT, PID_H, saturation_limit(NOMINAL))

    def law(theta, omega, t):
        return ctrl.update(PID_SETPOINT, theta, omega)
    return law, CONTROLLER_DESCRIPTION


def _nominal():
    from fmu_pendulum.rigid import RigidProperties
    # m, I, l of the default mesh (the tutorial prints 1.084296 kg, 0.044227 kg m², 0.181651 m)
    return RigidProperties(mass=1.084296, inertia=0.044227, l_com=0.181651, g=9.81)


NOMINAL = _nominal()
CONTROLLER_DESCRIPTION = ("controllers.design.pid.PID via controllers.design.defaults.make_controller('pid'), "
                          f"set-point pi/2 from rest, H={PID_H} s, saturation 3 m g l, nominal plant")


def run_comm(model, dt, H, t_end, law):
    """Master loop at communication step H with Mz = law(θ, ω, t) held over each step.

    FEM models go through `advance(Mz, H, dt)` (⌈H/dt⌉ equal internal steps, the FMU's
    semantics); models without `advance` take the same sub-steps with `step`.
    """
    n = int(round(t_end / H))
    t = np.arange(n + 1) * H
    th, om = np.empty(n + 1), np.empty(n + 1)
    th[0], om[0] = model.theta, model.omega
    for k in range(n):
        Mz = law(th[k], om[k], t[k])
        if hasattr(model, "advance"):
            model.advance(Mz, H, dt)
        else:
            m = max(1, math.ceil(H / dt - 1e-9))
            for _ in range(m):
                model.step(Mz, H / m)
        th[k + 1], om[k + 1] = model.theta, model.omega
    return t, th, om


def comm_scene(name):
    """(H, t_end, law) of the scenes driven at a fixed communication step, else None."""
    from pendulum_lab.scenes import BASIC
    if name == "pid":
        ctrl, _ = closed_loop_controller()
        return PID_H, PID_T_END, ctrl
    if name == "sine_gravity":
        sc = BASIC[name]
        return SINE_H, sc.t_end, lambda th, om, t: sc.torque(t)
    return None


def rigid_comm(props, name, theta0, omega0):
    from fmu_pendulum.rigid import RigidPendulum
    H, t_end, law = comm_scene(name)
    return run_comm(RigidPendulum(props, theta0, omega0), H, H, t_end, law)


# ---------------------------------------------------------------------------------- worker
def make_model(cfg, params, theta0, omega0, mesh):
    from fmu_pendulum import FullPendulum, SolverOptions
    kind = cfg["model"]
    if kind in FEM_SCHEMES:
        return FullPendulum(params, theta0, omega0, SolverOptions(scheme=kind), mesh=mesh)
    if kind == "tutorial":
        from pendulum_lab.tutorial_scheme import TutorialPendulum
        return TutorialPendulum(params, theta0, omega0, mesh=mesh,
                                tutorial_postprocessing=cfg.get("postproc", False))
    if kind == "reduced":  # hook: fmu_pendulum/reduced.py, same protocol as FullPendulum
        from fmu_pendulum.reduced.model import ReducedPendulum
        return ReducedPendulum(params, theta0=theta0, omega0=omega0, mesh=mesh)
    raise ValueError(f"unknown model {kind!r}")


def worker(cfg: dict) -> dict:
    from fmu_pendulum import PendulumParams
    from fmu_pendulum.body.geometry import make_mesh
    from pendulum_lab.scenes import BASIC, rigid_reference, run_scene

    base = PendulumParams(maxh=cfg["maxh"], order=cfg["order"])
    t0 = time.perf_counter()
    mesh = make_mesh(base)
    out = {"config": cfg, "scenes": {}, "mesh_s": time.perf_counter() - t0}
    for name in cfg.get("scenes", SCENE_NAMES):
        sc = BASIC.get(name)
        gravity = True if name == "pid" else sc.params["gravity"]
        p = base.with_(gravity=gravity)
        th0, om0 = (0.0, 0.0) if name == "pid" else (sc.theta0, sc.omega0)
        t0 = time.perf_counter()
        model = make_model(cfg, p, th0, om0, mesh)
        setup = time.perf_counter() - t0
        cs = comm_scene(name)  # the controller design (python-control) is not time stepping
        t0, c0 = time.perf_counter(), time.process_time()
        if cs is not None:
            H, t_end, law = cs
            t, th, om = run_comm(model, cfg["dt"], H, t_end, law)
        else:
            t, th, om = run_scene(model, sc, cfg["dt"])
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if cs is not None:
            _, thr, omr = rigid_comm(model.rigid, name, th0, om0)
        else:
            thr, omr = rigid_reference(model.rigid, sc, t)
        st = dict(model.stats)
        out["scenes"][name] = {
            "t": t.tolist(), "theta": th.tolist(), "omega": om.tolist(),
            "err_rigid_theta": float(np.max(np.abs(th - thr))),
            "err_rigid_omega": float(np.max(np.abs(om - omr))),
            "wall": wall, "cpu": cpu, "setup": setup, "t_sim": float(t[-1]), "stats": st,
            "ndof": int(getattr(model, "ndof", 0)),
            "inertia": model.rigid.inertia,
        }
        del model
    out["peak_rss_mb"] = peak_rss_mb()
    out["source_hash"] = source_hash()
    return out


# ---------------------------------------------------------------------------------- analysis
def common_error(a_t, a_y, b_t, b_y):
    """max |a − b| over the output times both trajectories have (grids are multiples of dt)."""
    ka = {round(t, 9): i for i, t in enumerate(a_t)}
    idx = [(ka[round(t, 9)], j) for j, t in enumerate(b_t) if round(t, 9) in ka]
    ia, ib = np.array(idx).T
    return float(np.max(np.abs(np.asarray(a_y)[ia] - np.asarray(b_y)[ib]))), len(idx)


def label(cfg):
    s = f"{cfg['model']} dt={cfg['dt']:g} maxh={cfg['maxh']:g} p={cfg['order']}"
    return s + (" +postproc" if cfg.get("postproc") else "")


def configurations(quick: bool, reduced: bool):
    d = {"maxh": 0.03, "order": 2}
    if quick:
        d = {"maxh": 0.06, "order": 2}
        ref = dict(REF, maxh=0.06, dt=0.005)
        chk = dict(REF, maxh=0.06, dt=0.01)
        cfgs = [ref, chk,
                dict(d, model="em2", dt=0.01), dict(d, model="em2", dt=0.005),
                dict(d, model="yoshida4", dt=0.02), dict(d, model="suzuki4", dt=0.04),
                dict(d, model="suzuki4", dt=0.02), dict(d, model="auto", dt=0.04),
                dict(d, model="tutorial", dt=0.01, scenes=["torque", "swing"])]
        return ref, chk, cfgs + ([dict(d, model="reduced", dt=0.01)] if reduced else [])
    cfgs = [dict(REF), dict(REF_CHECK)]
    for dt in (0.04, 0.02, 0.01, 0.005, 0.0025, 0.001):
        cfgs.append(dict(d, model="em2", dt=dt))
    for dt in (0.05, 0.04, 0.02, 0.01, 0.005):
        cfgs.append(dict(d, model="yoshida4", dt=dt))
    for dt in (0.1, 0.05, 0.04, 0.02, 0.01):
        cfgs.append(dict(d, model="suzuki4", dt=dt))
    for maxh in (0.03, 0.1):  # the FMU's scheme "auto" (suzuki4 above 0.015 s, yoshida4 below)
        cfgs.append(dict(model="auto", dt=0.04, maxh=maxh, order=2))
    for maxh in (0.045, 0.06, 0.1):   # mesh sweep at the two candidate defaults
        cfgs.append(dict(model="suzuki4", dt=0.04, maxh=maxh, order=2))
        cfgs.append(dict(model="yoshida4", dt=0.02, maxh=maxh, order=2))
    for order in (1, 3):
        cfgs.append(dict(model="suzuki4", dt=0.04, maxh=0.03, order=order))
    cfgs.append(dict(model="suzuki4", dt=0.04, maxh=0.06, order=3))
    cfgs.append(dict(d, model="tutorial", dt=0.01))
    cfgs.append(dict(d, model="tutorial", dt=0.005, scenes=["torque", "swing"]))
    cfgs.append(dict(d, model="tutorial", dt=0.01, postproc=True, scenes=["torque"]))
    if reduced:
        for dt in (0.04, 0.02, 0.01):
            cfgs.append(dict(d, model="reduced", dt=dt))
    return dict(REF), dict(REF_CHECK), cfgs


def analyse(results, ref_cfg):
    ref = next(r for r in results if r["config"] == ref_cfg)
    rows = []
    for r in results:
        cfg = r["config"]
        row = {"label": label(cfg), "model": cfg["model"], "dt": cfg["dt"], "maxh": cfg["maxh"],
               "order": cfg["order"], "postproc": bool(cfg.get("postproc", False)),
               "is_reference": cfg == ref_cfg}
        wall = tsim = steps = iters = setup = cpu = 0.0
        ok_all = True
        for name in SCENE_NAMES:
            s = r["scenes"].get(name)
            if s is None:
                ok_all = False
                continue
            q = ref["scenes"][name]
            eth, n = common_error(q["t"], q["theta"], s["t"], s["theta"])
            eom, _ = common_error(q["t"], q["omega"], s["t"], s["omega"])
            row[f"{name}_theta_err_ref"] = eth
            row[f"{name}_omega_err_ref"] = eom
            row[f"{name}_theta_err_rigid"] = s["err_rigid_theta"]
            row[f"{name}_omega_err_rigid"] = s["err_rigid_omega"]
            row[f"{name}_wall_per_sim_s"] = s["wall"] / s["t_sim"]
            wall += s["wall"]; tsim += s["t_sim"]; setup += s["setup"]
            cpu = (cpu + s["cpu"]) if ("cpu" in s and cpu is not None) else None
            steps += s["stats"]["steps"]; iters += s["stats"].get("newton_iterations", 0)
            row["newton_failures"] = row.get("newton_failures", 0) + s["stats"].get("newton_failures", 0)
            row["rejections"] = row.get("rejections", 0) + s["stats"].get("rejections", 0)
            row["ndof"] = s["ndof"]
        row["all_scenes"] = ok_all
        row["wall_per_sim_s"] = wall / tsim
        row["cpu_per_sim_s"] = cpu / tsim if cpu is not None else ""
        row["setup_s"] = setup / max(1, len(r["scenes"]))
        row["newton_per_step"] = iters / max(1.0, steps)
        row["peak_rss_mb"] = r["peak_rss_mb"]
        present = [n for n in SCENE_NAMES if n in r["scenes"]]
        row["max_theta_err_ref"] = max(row[f"{n}_theta_err_ref"] for n in present)
        row["max_omega_err_ref"] = max(row[f"{n}_omega_err_ref"] for n in present)
        row["max_theta_err_rigid"] = max(row[f"{n}_theta_err_rigid"] for n in present)
        row["max_omega_err_rigid"] = max(row[f"{n}_omega_err_rigid"] for n in present)
        rows.append(row)
    # baseline ratio: against the tutorial at dt 0.01 on the same (default) mesh
    # (wall per simulated second on the scenes both ran, so a partial baseline stays fair)
    base = [r for r in results if r["config"]["model"] == "tutorial" and r["config"]["dt"] == 0.01
            and not r["config"].get("postproc")]
    for x, r in zip(rows, results):
        if not base:
            x["speedup_vs_tutorial"] = ""
            continue
        common = [n for n in base[0]["scenes"] if n in r["scenes"]]
        def cost(res):
            return (sum(res["scenes"][n]["wall"] for n in common)
                    / sum(res["scenes"][n]["t_sim"] for n in common))
        x["speedup_vs_tutorial"] = cost(base[0]) / cost(r)
    # default: the cheapest FEM setting (full or reduced) meeting the θ tolerance on every scene
    # (both references); the FMU's defaults (fmu_pendulum.fidelity) are marked next to it
    ok = [x for x in rows if x["model"] in FEM_SCHEMES + ("reduced",) and x["all_scenes"]
          and not x["is_reference"] and x["max_theta_err_ref"] <= THETA_TOL
          and x["max_theta_err_rigid"] <= THETA_TOL]
    default = min(ok, key=lambda x: x["wall_per_sim_s"]) if ok else None
    full_default = {"model": fidelity.DEFAULT_SCHEME, "dt": fidelity.DEFAULT_DT_MAX,
                    "maxh": PendulumParams().maxh, "order": PendulumParams().order}
    fmu_default = dict(full_default, model=fidelity.DEFAULT_FIDELITY)
    for x in rows:
        x["is_default"] = x is default
        key = {k: x[k] for k in full_default}
        x["fmu_default"] = ("FMU default" if key == fmu_default else
                            "FMU default, fidelity=full" if key == full_default else "")
    return rows, default


def plot(rows, path, default, title, header, base_mesh=(0.03, 2)):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), sharey=False)
    groups = {}
    for x in rows:
        if x["is_reference"]:
            continue
        if x["model"] == "tutorial":
            key = "tutorial (Newmark, full Newton)" + (" + postproc" if x["postproc"] else "")
        elif (x["maxh"], x["order"]) == base_mesh:
            key = f"{x['model']} (dt sweep)"
        elif x["order"] == 2:
            key = f"{x['model']} dt={x['dt']:g} (maxh sweep)"
        else:
            key = f"{x['model']} dt={x['dt']:g} (order sweep)"
        groups.setdefault(key, []).append(x)
    for ax, col, ttl in ((axes[0], "max_theta_err_ref", "θ error vs finest FEM run"),
                         (axes[1], "max_theta_err_rigid", "θ error vs rigid ODE (same mesh)")):
        for key, xs in groups.items():
            xs = sorted(xs, key=lambda x: x["wall_per_sim_s"])
            c = [x["wall_per_sim_s"] for x in xs]
            e = [max(x[col], 1e-12) for x in xs]
            style = "s--" if "tutorial" in key else ("^:" if "sweep)" in key and "dt sweep" not in key else "o-")
            ax.loglog(c, e, style, label=key)
            for x, ci, ei in zip(xs, c, e):
                tag = f"{x['dt']:g}" if "dt sweep" in key or "tutorial" in key else \
                    (f"h{x['maxh']:g}" if "maxh" in key else f"p{x['order']}")
                ax.annotate(tag, (ci, ei), fontsize=6, xytext=(2, 2), textcoords="offset points")
        if default is not None:
            ax.loglog([default["wall_per_sim_s"]], [default[col]], "r*", ms=16,
                      label="cheapest with θ error ≤ 1e-4 (FMU default)")
        for x in rows:
            if x["fmu_default"] == "FMU default, fidelity=full":
                ax.loglog([x["wall_per_sim_s"]], [max(x[col], 1e-12)], "kD", ms=9, mfc="none",
                          label="FMU default for fidelity=full")
        ax.axhline(THETA_TOL, color="gray", lw=0.8, ls="--")
        ax.set_xlabel("wall seconds per simulated second (1 thread)")
        ax.set_ylabel("max |θ error| over the 4 scenes [rad]")
        ax.set_title(ttl, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_png(fig, path, header, dpi=120)


def markdown(rows, default):
    cols = ("setting", "θ err vs ref [rad]", "ω err vs ref [rad/s]", "θ err vs rigid [rad]",
            "wall s / sim s", "× faster than tutorial", "Newton it./step", "peak RSS [MB]", "dofs")
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    order = {"em2": 0, "yoshida4": 1, "suzuki4": 2, "auto": 3, "reduced": 4, "tutorial": 5}
    for x in sorted(rows, key=lambda x: (x["maxh"] != 0.03 or x["order"] != 2,
                                         order.get(x["model"], 9), x["maxh"], x["order"], -x["dt"])):
        name = x["label"] + ("" if x["all_scenes"] else " (torque, swing only)" if x["model"] == "tutorial" else "")
        if x["is_reference"]:
            name += " (reference)"
        marks = (["cheapest with θ err ≤ 1e-4"] if x["is_default"] else []) \
            + ([x["fmu_default"]] if x["fmu_default"] else [])
        if marks:
            name = f"**{name} ← {', '.join(marks)}**"
        sp = x["speedup_vs_tutorial"]
        lines.append("| " + " | ".join([
            name, f"{x['max_theta_err_ref']:.2e}", f"{x['max_omega_err_ref']:.2e}",
            f"{x['max_theta_err_rigid']:.2e}", f"{x['wall_per_sim_s']:.3g}",
            f"{sp:.3g}" if sp != "" else "", f"{x['newton_per_step']:.2f}",
            f"{x['peak_rss_mb']:.0f}", str(x.get("ndof", ""))]) + " |")
    return "\n".join(lines)


def markdown_per_scene(rows):
    """Per scene: θ error vs the reference and wall s per simulated s (open loop vs closed loop)."""
    head = ["setting"] + [f"{n}: θ err / wall" for n in SCENE_NAMES]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for x in rows:
        cells = [("**" + x["label"] + "**") if x["is_default"] or x["fmu_default"]
                 else x["label"]]
        for n in SCENE_NAMES:
            e = x.get(f"{n}_theta_err_ref")
            cells.append("" if e is None else f"{e:.1e} / {x[f'{n}_wall_per_sim_s']:.3g}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="coarse mesh, few configurations")
    ap.add_argument("--replot", action="store_true",
                    help="re-analyse the stored raw results instead of running")
    a = parse_or_work(ap, worker, argv)
    if a is None:
        return
    ref_cfg, chk_cfg, cfgs = configurations(a.quick, True)
    suffix = "_quick" if a.quick else ""
    raw_path = RESULTS / f"work_precision{suffix}_raw.json.gz"
    t_start = time.perf_counter()
    if a.replot:  # re-analyse the stored raw results (trajectories) without re-running
        raw = read_json(raw_path)
        info = restamp(raw.get("header") or raw.get("machine"))
        results, total = raw["results"], raw["total_wall_s"]
    else:
        info = result_header("work_precision")
        results = []
        for i, cfg in enumerate(cfgs):
            t0 = time.perf_counter()
            try:
                results.append(run_worker(Path(__file__), cfg))
            except RuntimeError as e:
                print(f"[{i + 1}/{len(cfgs)}] {label(cfg)} FAILED: {e}", flush=True)
                continue
            print(f"[{i + 1}/{len(cfgs)}] {label(cfg)}: {time.perf_counter() - t0:.1f} s", flush=True)
        total = round(time.perf_counter() - t_start, 1)
        info = seal(info, [r["source_hash"] for r in results])
        write_json(raw_path, info, {"results": results, "total_wall_s": total})
    rows, default = analyse(results, ref_cfg)
    chk = next(x for x in rows if x["label"] == label(chk_cfg))
    header = dict(info)
    header.update({
        "scenes": "torque 0.2 N m no gravity 1 s; swing theta0=1 gravity 1 s; sine_gravity 0.3 sin(2 pi t) 2 s; "
                  f"pid closed loop H={PID_H} s setpoint {PID_SETPOINT} rad {PID_T_END} s",
        "pid_controller": CONTROLLER_DESCRIPTION,
        "reference": label(ref_cfg),
        "reference_convergence": f"{label(chk_cfg)} differs from the reference by θ {chk['max_theta_err_ref']:.2e} rad, "
                                 f"ω {chk['max_omega_err_ref']:.2e} rad/s (max over scenes)",
        "error_rigid": "rigid ODE with m, I, l of the run's own mesh (closed loop for pid)",
        "cost": "wall s of time stepping per simulated second, setup excluded; Newton iterations per step of dt",
        "tutorial_baseline": "pendulum_lab.tutorial_scheme.TutorialPendulum, no per-step stress post-processing "
                             "unless postproc=True",
        "default_rule": f"cheapest FEM setting with max theta error <= {THETA_TOL} rad on every scene vs both references",
        "default": default["label"] if default else "none met the tolerance",
        "fmu_defaults": f"fidelity {fidelity.DEFAULT_FIDELITY}, scheme {fidelity.DEFAULT_SCHEME}, "
                        f"dt_max {fidelity.DEFAULT_DT_MAX}, maxh {PendulumParams().maxh}",
        "total_wall_s": total,
    })
    cols = ["label", "model", "dt", "maxh", "order", "postproc", "ndof", "is_reference", "is_default", "fmu_default",
            "all_scenes", "max_theta_err_ref", "max_omega_err_ref", "max_theta_err_rigid",
            "max_omega_err_rigid", "wall_per_sim_s", "cpu_per_sim_s", "speedup_vs_tutorial", "newton_per_step",
            "newton_failures", "rejections", "peak_rss_mb", "setup_s"]
    for n in SCENE_NAMES:
        cols += [f"{n}_theta_err_ref", f"{n}_omega_err_ref", f"{n}_theta_err_rigid",
                 f"{n}_omega_err_rigid", f"{n}_wall_per_sim_s"]
    write_csv(RESULTS / f"work_precision{suffix}.csv", rows, header, cols)
    plot(rows, RESULTS / f"work_precision{suffix}.png", default, base_mesh=(ref_cfg["maxh"], ref_cfg["order"]), title=
         f"work-precision ({'quick, maxh 0.06' if a.quick else 'default mesh maxh 0.03 unless noted'}); "
         f"{info['cpu']}, model sources {info['model_source_hash']}", header=header)
    md = markdown(rows, default) + "\n\nPer scene (θ error vs reference [rad] / wall s per simulated s):\n\n" \
        + markdown_per_scene(rows)
    write_md(RESULTS / f"work_precision{suffix}.md", header, md)
    print(md)
    print(f"reference check: {header['reference_convergence']}")
    print(f"default: {header['default']}; total {header['total_wall_s']} s")


if __name__ == "__main__":
    main()
