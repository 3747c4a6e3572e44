"""``steamlab-bench``: median step and stage times of the default steam scene, after warm-up.

The warm-up runs the scene until steam exists (so the particle stages do real work)
and compiles every kernel; the measured steps follow.  ``--render PX`` also times a
PX x PX ray-cast frame of the field the steps left.  Prints a table and JSON.

``--speed-vs-error`` measures instead, for every registered plugin of the kinds
advection, diffusion, pressure and drag, its error on the kind's analytic case and the
median seconds of one call (``steamlab.accuracy``); it prints a markdown table per case
with the Pareto front marked, and ``--out FILE.csv`` / ``--out FILE.nc`` writes the tidy
table (columns kind, case, plugin, variant, n, error, error_l1, error_linf, seconds,
pareto, default, overrides, note).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

STAGES = ("deposit", "phase_change", "velocity", "scalars", "drag", "motion")


def bench_size(n: int, warmup: int, steps: int, overrides: list[str], render_px: int = 0) -> dict:
    from .api import compose
    from .simulation import build_run

    cfg = compose([f"grid.shape=[{n},{n},{n}]", "run.progress=false", "render=none", *overrides])
    run = build_run(cfg)
    st = run.stepper
    st.initialise()
    dt = float(cfg.run.dt)
    for _ in range(warmup):
        st.step(dt)
    per = {s: [] for s in STAGES}
    total, iters, resid = [], [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        rep = st.step(dt)
        total.append(time.perf_counter() - t0)
        for s in STAGES:
            per[s].append(rep.seconds[s])
        iters.append(rep.pressure.iterations)
        resid.append(rep.pressure.residual)
    render_ms = None
    if render_px:
        from .registry import build

        rcfg = compose(["render=raycast", f"render.width={render_px}", f"render.height={render_px}"]).render
        renderer = build("render", rcfg, grid=run.grid)
        times = []
        for _ in range(6):
            t0 = time.perf_counter()
            renderer.render(run.grid, run.state.steam, run.state.droplets)
            times.append(time.perf_counter() - t0)
        render_ms = 1e3 * float(np.median(times[1:]))
    return {
        "size": n, "cells": n ** 3, "render_px": render_px, "median_render_ms": render_ms, "warmup_steps": warmup, "measured_steps": steps,
        "median_step_ms": 1e3 * float(np.median(total)),
        **{f"median_{s}_ms": 1e3 * float(np.median(per[s])) for s in STAGES},
        "particles": int(run.state.droplets.n),
        "pressure_iterations_median": float(np.median(iters)),
        "pressure_residual_max": float(np.max(resid)),
        "ns_per_cell": 1e9 * float(np.median(total)) / n ** 3,
    }


def machine() -> dict:
    import numba

    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "numba_threads": numba.get_num_threads(),
            "python": platform.python_version(), "numba": numba.__version__}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="steamlab-bench", description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64], help="cube edge lengths (default 32 64)")
    ap.add_argument("--warmup", type=int, default=120, help="steps before timing (steam must exist; default 120)")
    ap.add_argument("--steps", type=int, default=30, help="timed steps (default 30)")
    ap.add_argument("--render", type=int, default=0, metavar="PX",
                    help="also time one PX x PX render=raycast frame of the final field (median of 5 after warm-up)")
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    ap.add_argument("--speed-vs-error", action="store_true",
                    help="error on each kind's analytic case against median seconds per call, for every "
                         "registered plugin and variant (steamlab.accuracy), with the Pareto front")
    ap.add_argument("--kinds", nargs="+", default=None, metavar="KIND",
                    help="with --speed-vs-error: the kinds to measure (default: advection diffusion pressure drag)")
    ap.add_argument("--repeats", type=int, default=5,
                    help="with --speed-vs-error: timed calls per row after the error run (default 5)")
    ap.add_argument("--out", action="append", default=[], metavar="FILE",
                    help="with --speed-vs-error: write the table to FILE.csv or FILE.nc (may be repeated)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. scene=fig3_3 pressure.tol=1e-5")
    a = ap.parse_args(argv)
    if a.speed_vs_error:
        if a.overrides:
            ap.error("--speed-vs-error takes no Hydra overrides: it measures every plugin on its own case")
        return speed_vs_error_main(a)
    if a.out or a.kinds:
        ap.error("--out and --kinds go with --speed-vs-error")
    rows = [bench_size(n, a.warmup, a.steps, a.overrides, a.render) for n in a.sizes]
    out = {"machine": machine(), "overrides": a.overrides, "results": rows}
    m = out["machine"]
    print(f"# {m['cpu']}, {m['cores']} cores, numba {m['numba']} with {m['numba_threads']} threads")
    cols = ["size", "median_step_ms"] + [f"median_{s}_ms" for s in STAGES] + ["particles", "pressure_iterations_median"]
    if a.render:
        cols.append("median_render_ms")
    print(" | ".join(c.replace("median_", "").replace("_ms", " ms") for c in cols))
    for r in rows:
        print(" | ".join(f"{r[c]:.2f}" if isinstance(r[c], float) else str(r[c]) for c in cols))
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


def speed_vs_error_main(a) -> None:
    """``steamlab-bench --speed-vs-error``: the table of steamlab.accuracy, printed and written."""
    import sys

    from . import accuracy

    kinds = tuple(a.kinds or accuracy.KINDS)
    for k in kinds:
        if k not in accuracy.KINDS:
            raise SystemExit(f"steamlab-bench: no accuracy case for kind {k!r}; kinds: {', '.join(accuracy.KINDS)}")
    for path in a.out:
        if not path.endswith((".csv", ".nc")):
            raise SystemExit(f"steamlab-bench: --out {path}: give a .csv or .nc file")
    df = accuracy.speed_vs_error(sizes=a.sizes, kinds=kinds, repeats=a.repeats,
                                 progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    m = machine()
    print(f"# {m['cpu']}, {m['cores']} cores, numba {m['numba']} with {m['numba_threads']} threads; "
          f"median of {a.repeats} calls after warm-up")
    print(accuracy.format_table(df))
    on = df[df["default"]]
    for _, r in on.iterrows():
        print(f"default {r['kind']}={r['plugin']} ({r['case']}, n={r['n']}): "
              f"{'on' if r['pareto'] else 'NOT on'} the Pareto front")
    for path in a.out:
        accuracy.write(df, path)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
