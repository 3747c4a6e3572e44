"""``python benchmarks/pieces.py N WARMUP STEPS SET [SET ...]``: a step's pieces, timed for several
configurations stepped in turn in one process.

Each SET is a comma-separated list of Hydra overrides (``""`` for the defaults), e.g.
``scene=teacup,pressure.extrapolate=false``.  Every set gets its own run at N^3; after WARMUP
steps of each, in turn, the runs take STEPS more steps in turn, and the median milliseconds
of every piece of a step (``steamlab.core.stepper.PIECES``, in order) and of the whole step
are printed, one column per set.  Stepping the runs in turn puts them in the same machine
state, which one process after another does not (docs/performance.md)."""

import sys
import time

import numpy as np

import steamlab
from steamlab.core.build import build_run
from steamlab.core.stepper import PIECES, STAGES, StepReport


def main(argv: list[str]) -> dict:
    n, warmup, steps = int(argv[0]), int(argv[1]), int(argv[2])
    sets = [[o for o in a.split(",") if o] for a in argv[3:]]
    runs = []
    for overrides in sets:
        cfg = steamlab.compose([f"grid.shape=[{n},{n},{n}]", "run.progress=false", "render=none", *overrides])
        run = build_run(cfg)
        run.stepper.initialise()
        runs.append((run.stepper, float(cfg.run.dt)))
    for _ in range(warmup):
        for st, dt in runs:
            st.step(dt)
    names = [p for stage in STAGES for p in PIECES[stage]]
    times = [{p: [] for p in [*names, "step"]} for _ in runs]
    for _ in range(steps):
        for (st, dt), t in zip(runs, times):
            rep = StepReport()
            t_step = time.perf_counter()
            for p in names:  # Stepper.step's order, each piece timed
                t0 = time.perf_counter()
                getattr(st, "_" + p)(dt, rep)
                t[p].append(time.perf_counter() - t0)
            t["step"].append(time.perf_counter() - t_step)
            st.state.step += 1
            st.state.time += dt
    medians = [{p: 1e3 * float(np.median(v)) for p, v in t.items()} for t in times]
    print("piece".ljust(16), *[(",".join(s) or "defaults")[:30].rjust(31) for s in sets])
    for p in [*names, "step"]:
        print(p.ljust(16), *[f"{m[p]:31.2f}" for m in medians])
    return {",".join(s) or "defaults": m for s, m in zip(sets, medians)}


if __name__ == "__main__":
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    main(sys.argv[1:])
