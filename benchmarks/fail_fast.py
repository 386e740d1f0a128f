"""Bounded work: the folding cases through fmpy end with Discard, soon, with the state kept.

    python -m benchmarks fail_fast

The very soft rod (E = 1e7 Pa, default mesh, gravity) folds under the flexible scenes' loads:
the ±2 N m square wave (`very_soft_torque`) and the hold at π/2 (`very_soft_hold`, its linear
sag is 47 % of its length). Per case and fidelity (full; auto, the FMU's default), in a fresh
process through fmpy (`controllers.cosim.fmu_plant.FMUPlant`, the built .fmu): the wall time of
every communication step, the time and reason of the Discard, whether the outputs after it are
those before it (the state kept), and the wall time to the Discard. Bounds (issue 24): no
step over 10 s, the Discard within 3 minutes. Writes benchmarks/results/fail_fast.md.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import textwrap
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import RESULTS, ROOT, parse, result_header, seal, write_md  # noqa: E402

OUTPUTS = ("fail_fast.md",)
CASES = ("very_soft_torque", "very_soft_hold")
FIDELITIES = ("full", "auto")
STEP_LIMIT, RUN_LIMIT = 10.0, 180.0   # [s]

WORKER = textwrap.dedent("""
    import json, sys, time
    from controllers.cosim.fmu_plant import FMUPlant
    from controllers.cosim.plants import PlantStepError
    from pendulum_lab.scenes import FLEXIBLE, H
    fmu, scene, fidelity = sys.argv[1:4]
    sc = FLEXIBLE[scene]
    params = {k: v for k, v in sc.params.items()}
    plant = FMUPlant(fmu, dict(params, fidelity=fidelity, theta0=sc.theta0))
    t0 = time.perf_counter()
    plant.initialize()
    law = sc.law(plant.rigid_properties())
    walls, out, t = [], {"discard": None}, 0.0
    for k in range(int(round(sc.t_end / H))):
        th, om = plant.outputs()
        s = time.perf_counter()
        try:
            plant.step(law(th, om, t), t, H)
        except PlantStepError as e:
            walls.append(time.perf_counter() - s)
            out["discard"] = {"t": t, "reason": str(e)[-400:],
                              "kept": list(plant.outputs()) == [th, om]}
            break
        walls.append(time.perf_counter() - s)
        t = (k + 1) * H
    out.update(t_end=t, total=time.perf_counter() - t0, worst=max(walls),
               worst_at=H * walls.index(max(walls)), steps=len(walls))
    plant.close()
    print("@@" + json.dumps(out))
""")


def run_case(fmu: str, scene: str, fidelity: str) -> dict:
    proc = subprocess.run([sys.executable, "-c", WORKER, fmu, scene, fidelity], cwd=ROOT,
                          capture_output=True, text=True, timeout=3600)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("@@")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"{scene} {fidelity} (rc {proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads(lines[-1][2:])


def main(argv=None):
    from controllers.cosim.build import ensure_fmu
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parse(ap, argv)
    info = result_header("fail_fast", H=0.01, step_limit_s=STEP_LIMIT, run_limit_s=RUN_LIMIT)
    fmu = str(ensure_fmu(ROOT / "dist" / "FEMPendulum.fmu", rebuild=True))
    rows = ["| scene | fidelity | Discard at t [s] | state kept | wall to it [s] | worst step "
            "[s] (at t) | verdict | reason |", "|---|---|---|---|---|---|---|---|"]
    for scene in CASES:
        for fid in FIDELITIES:
            t0 = time.perf_counter()
            r = run_case(fmu, scene, fid)
            d = r["discard"]
            ok = r["worst"] <= STEP_LIMIT and d is not None and r["total"] <= RUN_LIMIT \
                and d["kept"]
            reason = (d["reason"].split("doStep discarded")[-1][:220].replace("|", "/")
                      if d else "completed")
            rows.append(f"| {scene} | {fid} | {d['t'] if d else '—'} | "
                        f"{d['kept'] if d else '—'} | {r['total']:.1f} | {r['worst']:.2f} "
                        f"({r['worst_at']:.2f}) | {'pass' if ok else 'FAIL'} | {reason} |")
            print(rows[-1], f"({time.perf_counter() - t0:.0f} s)", flush=True)
    body = "\n".join(["# Folding cases end with Discard", "",
                      f"Bounds: every communication step within {STEP_LIMIT:g} s of wall time, "
                      f"the Discard within {RUN_LIMIT:g} s, the outputs after it those before "
                      "it.", ""] + rows)
    write_md(RESULTS / "fail_fast.md", seal(info), body)


if __name__ == "__main__":
    main()
