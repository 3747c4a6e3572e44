"""``steamlab-bench``: median step and stage times of the default steam scene, after warm-up.

The warm-up runs the scene until steam exists (so the particle stages do real work)
and compiles every kernel; the measured steps follow.  ``--render PX`` also times a
PX x PX ray-cast frame of the field the steps left.  Prints a table and JSON.

Each size runs in a fresh interpreter (``python -m steamlab.bench --one N``; ``--in-process``
to keep one), so its ``peak_rss_mb`` (ru_maxrss: imports, compiled kernels and arrays) is
that size's alone; ``rss_end_mb`` is the resident set after the timed steps, ``array_mb``
the bytes of the run's arrays (State fields, droplet arrays at capacity, plugin
workspaces; untouched capacity is not resident).  ``floor_ms`` is the bytes the step must
move (``steamlab.bandwidth.step_bytes``, per stage in ``floor_<stage>_ms``) divided by
the STREAM-triad bandwidth measured at the start on numba's threads; ``floor_ratio`` is
the measured step over it.

``--peers`` runs the smoke-only step in taichi, warp and phiflow (those importable),
against steamlab's own in the same run, and the Poisson solve against pyamg
(``steamlab.peers``; ``pip install steamlab[peers]``).  ``--schemes`` is
``--speed-vs-error``.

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
import resource
import subprocess
import sys
import time

import numpy as np

STAGES = ("deposit", "phase_change", "velocity", "scalars", "drag", "motion")


def bench_size(n: int, warmup: int, steps: int, overrides: list[str], render_px: int = 0) -> dict:
    from .api import compose
    from .bandwidth import array_bytes, step_bytes
    from .simulation import build_run

    cfg = compose([f"grid.shape=[{n},{n},{n}]", "run.progress=false", "render=none", *overrides])
    rss_before = rss_mb()
    run = build_run(cfg)
    st = run.stepper
    st.initialise()
    dt = float(cfg.run.dt)
    for _ in range(warmup):
        st.step(dt)
    per = {s: [] for s in STAGES}
    total, iters, resid, subs = [], [], [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        rep = st.step(dt)
        total.append(time.perf_counter() - t0)
        for s in STAGES:
            per[s].append(rep.seconds[s])
        iters.append(rep.pressure.iterations)
        resid.append(rep.pressure.residual)
        subs.append(rep.diffusion_substeps)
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
        "diffusion_substeps_median": float(np.median(subs)),
        "ns_per_cell": 1e9 * float(np.median(total)) / n ** 3,
        "array_mb": array_bytes(run) / 2 ** 20,
        **{f"bytes_{k}": v for k, v in step_bytes(run, float(np.median(iters)), int(np.median(subs))).items()},
        "peak_rss_mb": peak_rss_mb(),
        "rss_before_run_mb": rss_before,
        "rss_end_mb": rss_mb(),
    }


def _status_mb(key: str) -> float | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def rss_mb() -> float:
    """This process's resident set now (VmRSS of /proc/self/status), MB; NaN where there is none."""
    v = _status_mb("VmRSS")
    return float("nan") if v is None else v


def peak_rss_mb() -> float:
    """This process's peak resident set, MB: VmHWM of /proc/self/status (its own address space:
    ru_maxrss would carry over the parent's peak across fork and exec), else ru_maxrss (KiB on Linux)."""
    v = _status_mb("VmHWM")
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0 if v is None else v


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


def bench_in_subprocess(n: int, warmup: int, steps: int, overrides: list[str], render_px: int = 0) -> dict:
    """``bench_size`` in a fresh interpreter (``python -m steamlab.bench --one N``), so that its
    ``peak_rss_mb`` (the child's VmHWM) belongs to that size alone; ``-P`` keeps a checkout in the
    working directory from shadowing the installed steamlab."""
    cmd = [sys.executable, "-P", "-m", "steamlab.bench", "--one", str(n), "--warmup", str(warmup), "--steps", str(steps),
           "--render", str(render_px), *overrides]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"steamlab-bench: size {n} failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def add_floor(row: dict, bandwidth: float) -> dict:
    """floor_ms = bytes the step must move / measured bandwidth; ratio = measured step / floor."""
    row["floor_ms"] = 1e3 * row["bytes_total"] / bandwidth
    row["floor_ratio"] = row["median_step_ms"] / row["floor_ms"] if row["floor_ms"] > 0 else None
    for s in STAGES:
        f = 1e3 * row[f"bytes_{s}"] / bandwidth
        row[f"floor_{s}_ms"] = f
    return row


def print_table(cols: list[str], rows: list[dict]) -> None:
    print(" | ".join(c.replace("median_", "").replace("_ms", " ms") for c in cols))
    for r in rows:
        print(" | ".join(f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="steamlab-bench", description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128], help="cube edge lengths (default 32 64 128)")
    ap.add_argument("--warmup", type=int, default=120, help="steps before timing (steam must exist; default 120)")
    ap.add_argument("--steps", type=int, default=30, help="timed steps (default 30)")
    ap.add_argument("--render", type=int, default=0, metavar="PX",
                    help="also time one PX x PX render=raycast frame of the final field (median of 5 after warm-up)")
    ap.add_argument("--json", default=None, help="also write the results to this JSON file")
    ap.add_argument("--in-process", action="store_true",
                    help="run every size in this process (peak_rss_mb is then cumulative)")
    ap.add_argument("--stream-mb", type=int, default=128, help="MB per array of the STREAM triad (default 128)")
    ap.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--speed-vs-error", "--schemes", dest="speed_vs_error", action="store_true",
                    help="error on each kind's analytic case against median seconds per call, for every "
                         "registered plugin and variant (steamlab.accuracy), with the Pareto front")
    ap.add_argument("--peers", action="store_true",
                    help="the smoke-only step in taichi, warp, phiflow (those importable) against steamlab's own, "
                         "and the 128^3 Poisson solve against pyamg (steamlab.peers; extra 'peers')")
    ap.add_argument("--peer-warmup", type=int, default=3, help="with --peers: smoke steps before timing (default 3)")
    ap.add_argument("--peer-steps", type=int, default=5, help="with --peers: timed smoke steps (default 5)")
    ap.add_argument("--only", nargs="+", default=None, metavar="PEER",
                    help="with --peers: only these of taichi warp phiflow")
    ap.add_argument("--poisson-size", type=int, default=128, help="with --peers: edge of the Poisson comparison against pyamg (default 128; 0: none)")
    ap.add_argument("--kinds", nargs="+", default=None, metavar="KIND",
                    help="with --speed-vs-error: the kinds to measure (default: advection diffusion pressure drag)")
    ap.add_argument("--repeats", type=int, default=5,
                    help="with --speed-vs-error: timed calls per row after the error run (default 5)")
    ap.add_argument("--out", action="append", default=[], metavar="FILE",
                    help="with --speed-vs-error: write the table to FILE.csv or FILE.nc (may be repeated)")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. scene=fig3_3 pressure.tol=1e-5")
    a = ap.parse_args(argv)
    if a.one is not None:
        print(json.dumps(bench_size(a.one, a.warmup, a.steps, a.overrides, a.render)))
        return
    if a.speed_vs_error:
        if a.overrides:
            ap.error("--speed-vs-error takes no Hydra overrides: it measures every plugin on its own case")
        return speed_vs_error_main(a)
    if a.out or a.kinds:
        ap.error("--out and --kinds go with --speed-vs-error")
    if a.peers:
        from . import peers

        return peers.main(a)
    from .bandwidth import stream_triad

    bw = stream_triad(a.stream_mb)
    run_one = bench_size if a.in_process else bench_in_subprocess
    if not a.in_process:
        # fill numba's cache first, so that no measured process holds the compiler's memory
        bench_in_subprocess(8, 2, 1, a.overrides, 16 if a.render else 0)
    rows = [add_floor(run_one(n, a.warmup, a.steps, a.overrides, a.render), bw) for n in a.sizes]
    out = {"machine": machine(), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "bandwidth_gb_s": bw / 1e9, "overrides": a.overrides, "results": rows}
    print(header(out))
    cols = ["size", "median_step_ms"] + [f"median_{s}_ms" for s in STAGES] + [
        "particles", "pressure_iterations_median", "pressure_residual_max", "peak_rss_mb", "rss_end_mb", "array_mb",
        "floor_ms", "floor_ratio"]
    if a.render:
        cols.append("median_render_ms")
    print_table(cols, rows)
    print("# floor per stage (ms): bytes the stage must move / bandwidth (steamlab.bandwidth.step_bytes)")
    print_table(["size"] + [f"floor_{s}_ms" for s in STAGES], rows)
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


def header(out: dict) -> str:
    m = out["machine"]
    load = ""
    try:
        load = ", load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        pass
    return (f"# {out['date']}: {m['cpu']}, {m['cores']} cores, numba {m['numba']} with {m['numba_threads']} threads"
            f"{load}; STREAM triad {out['bandwidth_gb_s']:.2f} GB/s")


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
