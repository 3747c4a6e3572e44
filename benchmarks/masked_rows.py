"""``python benchmarks/masked_rows.py N [overrides]``: the masked stencils' plain-row path against the general one.

Builds ``scene=teacup`` (or the overrides' scene) at N^3 and times, on the finest level of
``pressure=masked_mgpcg``'s hierarchy with random data, one red-black sweep, the residual and
the matrix-vector product, each with the level's plain-row flags and with all flags 0 (the
general stencil everywhere): 15 rounds after a warm-up call, the two in alternating order, 5
calls a sample; prints the medians (ms) and checks that both give the same bits."""

import sys
import time

import numpy as np

import steamlab
from steamlab.core.build import build_run
from steamlab.pressure import masked_mgpcg as mm
from steamlab.pressure.masked import matvec_dot, residual


def main(argv: list[str]) -> None:
    n = int(argv[0])
    cfg = steamlab.compose(
        [f"grid.shape=[{n},{n},{n}]", "run.progress=false", "render=none", "scene=teacup", *argv[1:]]
    )
    run = build_run(cfg)
    ws = run.stepper.pressure.workspace(run.grid)
    rng = np.random.default_rng(0)
    x, b, r = (rng.standard_normal(run.grid.shape) for _ in range(3))
    fu, fv, fw = (
        mm.faces(buf, off, ws.dims, 0, a)
        for a, (buf, off) in enumerate(((ws.wus, ws.offu), (ws.wvs, ws.offv), (ws.wws, ws.offw)))
    )
    d, inv_d = ws._view(ws.ds, 0), ws._view(ws.ids, 0)
    plain = mm.rows(ws.plains, ws.offr, ws.dims, 0)
    general = np.zeros_like(plain)
    sol, partial = ws.sol, ws.partial
    calls = {
        "sweep": lambda f: mm.sweep_forward(x, b, inv_d, fu, fv, fw, f, ws.bx, ws.by, False),
        "residual": lambda f: residual(b, x, r, fu, fv, fw, d, f, ws.bx, ws.by, partial),
        "matvec": lambda f: matvec_dot(x, r, sol.fu, sol.fv, sol.fw, ws.diag, f, ws.bx, ws.by, partial),
    }
    x0 = x.copy()
    for name, call in calls.items():
        outs = []
        for flags in (general, plain):
            x[...] = x0
            call(flags)
            outs.append((x.copy(), r.copy()))
        same = all(np.array_equal(a, c) for a, c in zip(*outs))
        print(f"{name}: the same bits on both paths: {same}")
    times = {name: {"plain": [], "general": []} for name in calls}
    for rnd in range(15):
        for name, call in calls.items():
            order = (("plain", plain), ("general", general))
            for label, flags in order if rnd % 2 == 0 else order[::-1]:
                call(flags)
                t0 = time.perf_counter()
                for _ in range(5):
                    call(flags)
                times[name][label].append((time.perf_counter() - t0) / 5 * 1e3)
    print(f"{n}^3, plain rows {plain.mean():.0%} of the finest level's")
    for name in calls:
        g, p = (float(np.median(times[name][k])) for k in ("general", "plain"))
        print(f"{name:9s} general {g:.3f} ms  plain rows {p:.3f} ms  ratio {g / p:.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
