"""Initialization cost against problem size: what `PendulumParams.max_dofs` is chosen from.

For a range of maxh and order, a fresh subprocess per configuration builds the model as the FMU
does (fidelity.make_model) and records the wall time and the peak RSS of the build, then (full
fidelity) of one 0.01 s step, whose first factorization is the other large allocation. Also
records the size estimate (fmu_pendulum/sizing.py) against the real dof count.

    python benchmarks/init_cost.py [--configs full:0.03:2 reduced:0.01:2 ...]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import (RESULTS, add_run_args, peak_rss_mb, require_committed,  # noqa: E402
                    result_header, run_worker, seal, source_hash, write_csv)

OUTPUTS = ("init_cost.csv",)

DEFAULT = ["full:0.03:2", "reduced:0.03:2", "full:0.01:2", "reduced:0.01:2", "full:0.005:2",
           "reduced:0.005:2", "full:0.0035:2", "reduced:0.0035:2", "full:0.03:4",
           "reduced:0.03:4", "full:0.01:4", "reduced:0.01:4"]


def worker(cfg: dict) -> dict:
    from fmu_pendulum import PendulumParams, SolverOptions, fidelity
    from fmu_pendulum.sizing import estimate
    p = PendulumParams(maxh=cfg["maxh"], order=cfg["order"], max_dofs=10 ** 9)
    est = estimate(p).dofs
    t0 = time.perf_counter()
    m = fidelity.make_model(cfg["fidelity"], p, 0.5, 0.0, SolverOptions(scheme="auto"))
    t_init = time.perf_counter() - t0
    rss_init = peak_rss_mb()
    t0 = time.perf_counter()
    m.advance(0.0, 0.01, 0.01)
    t_step = time.perf_counter() - t0
    from fmu_pendulum.body.geometry import make_mesh
    from ngsolve import VectorH1
    ndof = VectorH1(make_mesh(p), order=p.order).ndof + 2
    return {**cfg, "dofs": ndof, "estimate": est, "t_init": t_init, "rss_init_mb": rss_init,
            "t_first_step": t_step, "rss_step_mb": peak_rss_mb(), "source_hash": source_hash()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worker")
    ap.add_argument("--configs", nargs="*", default=DEFAULT, help="fidelity:maxh:order")
    a = add_run_args(ap).parse_args()
    if a.worker:
        print(json.dumps(worker(json.loads(a.worker))))
        return
    require_committed(a.allow_dirty)
    info, rows, hashes = result_header("init_cost"), [], []
    for c in a.configs:
        fid, maxh, order = c.split(":")
        cfg = {"fidelity": fid, "maxh": float(maxh), "order": int(order)}
        try:
            r = run_worker(Path(__file__), cfg, timeout=600)
            hashes.append(r.pop("source_hash"))
        except Exception as e:
            r = {**cfg, "error": str(e)[-300:]}
        print(r, flush=True)
        rows.append(r)
    write_csv(RESULTS / "init_cost.csv", rows, seal(info, hashes))


if __name__ == "__main__":
    main()
