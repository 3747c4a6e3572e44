"""``python -m benchmarks.peers`` (or ``steamlab-bench --peers``): the same smoke-only step in the
peers that install from PyPI
(taichi, warp-lang, phiflow; ``pip install ".[peers]"``), steamlab's own smoke-only
and full steam steps measured in the same run, and the Poisson solve against pyamg.

**The smoke-only step** (every peer, n^3 cells, h = 1, dt = 0.1): a hot, dense source in
a small block at the bottom centre is set each step; semi-Lagrangian advection (Euler
backtrace, trilinear) of density, temperature and the three MAC face velocities;
buoyancy ``w += dt (k_b (T - T_a) - g rho)``; projection by CG to relative residual
1e-5 (``TOL``), warm-started from the last pressure.  No particles.  taichi and warp
implement it here in their kernel languages on a MAC grid (arrays indexed [x, y, z])
with plain (unpreconditioned) CG and every side *open* (p = 0 outside, the system is
then definite); phiflow uses its own idiom (``advect.semi_lagrangian``,
``fluid.make_incompressible`` with ``Solve('CG', TOL, 0)``), walls all round.
steamlab's smoke step is its own stepper with ``scene.terms.particles=false
scene.terms.confinement=false``; it is measured twice: with its default numerics
(MUSCL, exact FFT pressure) and like for like (``advection=semi_lagrangian
advection.interpolation=linear advection.backtrace=euler pressure=mgpcg
pressure.tol=1e-5``).  Times are the median of ``steps`` steps after ``warmup``.

**The Poisson comparison** (``--poisson-size``, default 128): steamlab's system (walls at
the sides and bottom, open top) with the right-hand side of a random face-velocity
field; pyamg's Ruge-Stuben hierarchy as the preconditioner of scipy's CG
(``ml.aspreconditioner()``) to relative residual 1e-6 from p = 0, solve time only (the
setup reported apart), against steamlab's ``mgpcg`` solve (``Workspace.solve``, the
same tolerance, from p = 0) and ``fft`` (its whole ``project``, divergence and
gradient included).  Residuals are recomputed with the assembled matrix.
"""

import time

import numpy as np

TOL = 1e-5
DT = 0.1
K_B, T_A, GRAV = 0.1, 0.0, 0.05  # buoyancy of the peers' smoke step


LAST_ITERATIONS: dict = {}  # CG iterations of the last timed step of taichi / warp


def _median_ms(fn, warmup: int, steps: int) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(steps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


# ---------------------------------------------------------------- steamlab


SMOKE = ["scene.terms.particles=false", "scene.terms.confinement=false"]
LIKE = [
    "advection=semi_lagrangian",
    "advection.interpolation=linear",
    "advection.backtrace=euler",
    "pressure=mgpcg",
    f"pressure.tol={TOL}",
]


def steamlab_step(n: int, warmup: int, steps: int, overrides: list[str]) -> float:
    from steamlab.api import compose
    from steamlab.core.build import build_run

    cfg = compose([f"grid.shape=[{n},{n},{n}]", "run.progress=false", "render=none", *overrides])
    run = build_run(cfg)
    run.stepper.initialise()
    dt = float(cfg.run.dt)
    return _median_ms(lambda: run.stepper.step(dt), warmup, steps)


# ---------------------------------------------------------------- taichi


def taichi_smoke(n: int, warmup: int, steps: int, threads: int) -> float:
    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f64, cpu_max_num_threads=threads, log_level=ti.WARN)
    f64 = ti.f64
    rho, rho2, T, T2 = (ti.field(f64, shape=(n, n, n)) for _ in range(4))
    p, r, d, q, b = (ti.field(f64, shape=(n, n, n)) for _ in range(5))
    u, u2 = ti.field(f64, shape=(n + 1, n, n)), ti.field(f64, shape=(n + 1, n, n))
    v, v2 = ti.field(f64, shape=(n, n + 1, n)), ti.field(f64, shape=(n, n + 1, n))
    w, w2 = ti.field(f64, shape=(n, n, n + 1)), ti.field(f64, shape=(n, n, n + 1))

    @ti.func
    def sample(a, x, y, z, ox, oy, oz):
        sx, sy, sz = a.shape
        fx = ti.min(ti.max(x - ox, 0.0), sx - 1.0)
        fy = ti.min(ti.max(y - oy, 0.0), sy - 1.0)
        fz = ti.min(ti.max(z - oz, 0.0), sz - 1.0)
        i = ti.min(ti.cast(fx, ti.i32), sx - 2)
        j = ti.min(ti.cast(fy, ti.i32), sy - 2)
        k = ti.min(ti.cast(fz, ti.i32), sz - 2)
        tx, ty, tz = fx - i, fy - j, fz - k
        c00 = a[i, j, k] * (1 - tx) + a[i + 1, j, k] * tx
        c10 = a[i, j + 1, k] * (1 - tx) + a[i + 1, j + 1, k] * tx
        c01 = a[i, j, k + 1] * (1 - tx) + a[i + 1, j, k + 1] * tx
        c11 = a[i, j + 1, k + 1] * (1 - tx) + a[i + 1, j + 1, k + 1] * tx
        return (c00 * (1 - ty) + c10 * ty) * (1 - tz) + (c01 * (1 - ty) + c11 * ty) * tz

    @ti.func
    def vel(x, y, z):
        return ti.Vector(
            [sample(u, x, y, z, 0.0, 0.5, 0.5), sample(v, x, y, z, 0.5, 0.0, 0.5), sample(w, x, y, z, 0.5, 0.5, 0.0)]
        )

    @ti.kernel
    def advect(a: ti.template(), out: ti.template(), ox: f64, oy: f64, oz: f64):
        for i, j, k in out:
            x, y, z = i + ox, j + oy, k + oz
            c = vel(x, y, z)
            out[i, j, k] = sample(a, x - DT * c[0], y - DT * c[1], z - DT * c[2], ox, oy, oz)

    @ti.kernel
    def source():
        for i, j, k in rho:
            if abs(i - n // 2) < max(1, n // 8) and abs(j - n // 2) < max(1, n // 8) and k < max(1, n // 16):
                rho[i, j, k] = 1.0
                T[i, j, k] = 1.0

    @ti.kernel
    def buoyancy():
        for i, j, k in w:
            if 0 < k < n:
                tt = 0.5 * (T[i, j, k - 1] + T[i, j, k])
                rr = 0.5 * (rho[i, j, k - 1] + rho[i, j, k])
                w[i, j, k] += DT * (K_B * (tt - T_A) - GRAV * rr)

    @ti.kernel
    def divergence() -> f64:
        s = 0.0
        for i, j, k in b:
            b[i, j, k] = -(u[i + 1, j, k] - u[i, j, k] + v[i, j + 1, k] - v[i, j, k] + w[i, j, k + 1] - w[i, j, k])
            s += b[i, j, k] * b[i, j, k]
        return s

    @ti.func
    def lap(a, i, j, k):
        s = 6.0 * a[i, j, k]
        if i > 0:
            s -= a[i - 1, j, k]
        if i < n - 1:
            s -= a[i + 1, j, k]
        if j > 0:
            s -= a[i, j - 1, k]
        if j < n - 1:
            s -= a[i, j + 1, k]
        if k > 0:
            s -= a[i, j, k - 1]
        if k < n - 1:
            s -= a[i, j, k + 1]
        return s

    @ti.kernel
    def residual() -> f64:
        s = 0.0
        for i, j, k in r:
            r[i, j, k] = b[i, j, k] - lap(p, i, j, k)
            d[i, j, k] = r[i, j, k]
            s += r[i, j, k] * r[i, j, k]
        return s

    @ti.kernel
    def matvec() -> f64:
        s = 0.0
        for i, j, k in q:
            q[i, j, k] = lap(d, i, j, k)
            s += d[i, j, k] * q[i, j, k]
        return s

    @ti.kernel
    def update(alpha: f64) -> f64:
        s = 0.0
        for I in ti.grouped(p):
            p[I] += alpha * d[I]
            r[I] -= alpha * q[I]
            s += r[I] * r[I]
        return s

    @ti.kernel
    def direction(beta: f64):
        for I in ti.grouped(d):
            d[I] = r[I] + beta * d[I]

    @ti.kernel
    def gradient():  # p = 0 outside (if-statements: a conditional expression would read both sides)
        for i, j, k in u:
            if i < n:
                u[i, j, k] -= p[i, j, k]
            if i > 0:
                u[i, j, k] += p[i - 1, j, k]
        for i, j, k in v:
            if j < n:
                v[i, j, k] -= p[i, j, k]
            if j > 0:
                v[i, j, k] += p[i, j - 1, k]
        for i, j, k in w:
            if k < n:
                w[i, j, k] -= p[i, j, k]
            if k > 0:
                w[i, j, k] += p[i, j, k - 1]

    def project():
        bb = divergence()
        if bb == 0.0:
            return 0
        rr = residual()
        it = 0
        while rr > TOL * TOL * bb and it < 2000:
            alpha = rr / matvec()
            rr_new = update(alpha)
            direction(rr_new / rr)
            rr = rr_new
            it += 1
        gradient()
        LAST_ITERATIONS["taichi"] = it
        return it

    def step():
        source()
        advect(rho, rho2, 0.5, 0.5, 0.5)
        advect(T, T2, 0.5, 0.5, 0.5)
        rho.copy_from(rho2)
        T.copy_from(T2)
        advect(u, u2, 0.0, 0.5, 0.5)
        advect(v, v2, 0.5, 0.0, 0.5)
        advect(w, w2, 0.5, 0.5, 0.0)
        u.copy_from(u2)
        v.copy_from(v2)
        w.copy_from(w2)
        buoyancy()
        project()
        ti.sync()

    ms = _median_ms(step, warmup, steps)
    ti.reset()
    return ms


# ---------------------------------------------------------------- warp


def warp_smoke(n: int, warmup: int, steps: int) -> float:
    import warp as wp

    wp.config.quiet = True
    wp.init()
    _warp_kernels()
    K = _WARP
    dev = "cpu"
    z = lambda *s: wp.zeros(s, dtype=wp.float64, device=dev)  # noqa: E731
    rho, rho2, T, T2, p, r, d, q, b = (z(n, n, n) for _ in range(9))
    u, u2 = z(n + 1, n, n), z(n + 1, n, n)
    v, v2 = z(n, n + 1, n), z(n, n + 1, n)
    w, w2 = z(n, n, n + 1), z(n, n, n + 1)
    acc = z(1)
    nn = (n, n, n)

    def red(kernel, dim, inputs):
        acc.zero_()
        wp.launch(kernel, dim=dim, inputs=[*inputs, acc], device=dev)
        return float(acc.numpy()[0])

    def project():
        bb = red(K["divergence"], nn, [u, v, w, b])
        if bb == 0.0:
            return 0
        rr = red(K["residual"], nn, [b, p, r, d, n])
        it = 0
        while rr > TOL * TOL * bb and it < 2000:
            alpha = rr / red(K["matvec"], nn, [d, q, n])
            rr_new = red(K["update"], nn, [p, r, d, q, wp.float64(alpha)])
            wp.launch(K["direction"], dim=nn, inputs=[d, r, wp.float64(rr_new / rr)], device=dev)
            rr = rr_new
            it += 1
        wp.launch(K["gradient"], dim=(n + 1, n + 1, n + 1), inputs=[u, v, w, p, n], device=dev)
        LAST_ITERATIONS["warp"] = it
        return it

    def step():
        wp.launch(K["source"], dim=nn, inputs=[rho, T, n], device=dev)
        for a, o, off in (
            (rho, rho2, (0.5, 0.5, 0.5)),
            (T, T2, (0.5, 0.5, 0.5)),
            (u, u2, (0.0, 0.5, 0.5)),
            (v, v2, (0.5, 0.0, 0.5)),
            (w, w2, (0.5, 0.5, 0.0)),
        ):
            wp.launch(K["advect"], dim=o.shape, inputs=[a, o, u, v, w, *(wp.float64(x) for x in off)], device=dev)
        for a, o in ((rho, rho2), (T, T2), (u, u2), (v, v2), (w, w2)):
            wp.copy(a, o)
        wp.launch(K["buoyancy"], dim=w.shape, inputs=[w, T, rho, n], device=dev)
        project()
        wp.synchronize()

    return _median_ms(step, warmup, steps)


_WARP: dict = {}


def _warp_kernels():
    if _WARP:
        return
    import warp as wp

    A = wp.array3d(dtype=wp.float64)
    A1 = wp.array(dtype=wp.float64)
    f = wp.float64

    @wp.func
    def sample(a: A, x: f, y: f, z: f, ox: f, oy: f, oz: f):
        sx, sy, sz = a.shape[0], a.shape[1], a.shape[2]
        fx = wp.min(wp.max(x - ox, f(0.0)), f(sx - 1))
        fy = wp.min(wp.max(y - oy, f(0.0)), f(sy - 1))
        fz = wp.min(wp.max(z - oz, f(0.0)), f(sz - 1))
        i = wp.min(int(fx), sx - 2)
        j = wp.min(int(fy), sy - 2)
        k = wp.min(int(fz), sz - 2)
        tx = fx - f(i)
        ty = fy - f(j)
        tz = fz - f(k)
        one = f(1.0)
        c00 = a[i, j, k] * (one - tx) + a[i + 1, j, k] * tx
        c10 = a[i, j + 1, k] * (one - tx) + a[i + 1, j + 1, k] * tx
        c01 = a[i, j, k + 1] * (one - tx) + a[i + 1, j, k + 1] * tx
        c11 = a[i, j + 1, k + 1] * (one - tx) + a[i + 1, j + 1, k + 1] * tx
        return (c00 * (one - ty) + c10 * ty) * (one - tz) + (c01 * (one - ty) + c11 * ty) * tz

    @wp.kernel
    def advect(a: A, out: A, u: A, v: A, w: A, ox: f, oy: f, oz: f):
        i, j, k = wp.tid()
        x = f(i) + ox
        y = f(j) + oy
        z = f(k) + oz
        h = f(0.5)
        zero = f(0.0)
        cu = sample(u, x, y, z, zero, h, h)
        cv = sample(v, x, y, z, h, zero, h)
        cw = sample(w, x, y, z, h, h, zero)
        dt = f(DT)
        out[i, j, k] = sample(a, x - dt * cu, y - dt * cv, z - dt * cw, ox, oy, oz)

    @wp.kernel
    def source(rho: A, T: A, n: int):
        i, j, k = wp.tid()
        m = wp.max(1, n // 8)
        if wp.abs(i - n // 2) < m and wp.abs(j - n // 2) < m and k < wp.max(1, n // 16):
            rho[i, j, k] = f(1.0)
            T[i, j, k] = f(1.0)

    @wp.kernel
    def buoyancy(w: A, T: A, rho: A, n: int):
        i, j, k = wp.tid()
        if k > 0 and k < n:
            tt = f(0.5) * (T[i, j, k - 1] + T[i, j, k])
            rr = f(0.5) * (rho[i, j, k - 1] + rho[i, j, k])
            w[i, j, k] = w[i, j, k] + f(DT) * (f(K_B) * (tt - f(T_A)) - f(GRAV) * rr)

    @wp.kernel
    def divergence(u: A, v: A, w: A, b: A, acc: A1):
        i, j, k = wp.tid()
        x = -(u[i + 1, j, k] - u[i, j, k] + v[i, j + 1, k] - v[i, j, k] + w[i, j, k + 1] - w[i, j, k])
        b[i, j, k] = x
        wp.atomic_add(acc, 0, x * x)

    @wp.func
    def lap(a: A, i: int, j: int, k: int, n: int):
        s = f(6.0) * a[i, j, k]
        if i > 0:
            s = s - a[i - 1, j, k]
        if i < n - 1:
            s = s - a[i + 1, j, k]
        if j > 0:
            s = s - a[i, j - 1, k]
        if j < n - 1:
            s = s - a[i, j + 1, k]
        if k > 0:
            s = s - a[i, j, k - 1]
        if k < n - 1:
            s = s - a[i, j, k + 1]
        return s

    @wp.kernel
    def residual(b: A, p: A, r: A, d: A, n: int, acc: A1):
        i, j, k = wp.tid()
        x = b[i, j, k] - lap(p, i, j, k, n)
        r[i, j, k] = x
        d[i, j, k] = x
        wp.atomic_add(acc, 0, x * x)

    @wp.kernel
    def matvec(d: A, q: A, n: int, acc: A1):
        i, j, k = wp.tid()
        x = lap(d, i, j, k, n)
        q[i, j, k] = x
        wp.atomic_add(acc, 0, d[i, j, k] * x)

    @wp.kernel
    def update(p: A, r: A, d: A, q: A, alpha: f, acc: A1):
        i, j, k = wp.tid()
        p[i, j, k] = p[i, j, k] + alpha * d[i, j, k]
        x = r[i, j, k] - alpha * q[i, j, k]
        r[i, j, k] = x
        wp.atomic_add(acc, 0, x * x)

    @wp.kernel
    def direction(d: A, r: A, beta: f):
        i, j, k = wp.tid()
        d[i, j, k] = r[i, j, k] + beta * d[i, j, k]

    @wp.kernel
    def gradient(u: A, v: A, w: A, p: A, n: int):
        i, j, k = wp.tid()
        zero = f(0.0)
        if j < n and k < n:
            hi = zero
            lo = zero
            if i < n:
                hi = p[i, j, k]
            if i > 0:
                lo = p[i - 1, j, k]
            u[i, j, k] = u[i, j, k] - (hi - lo)
        if i < n and k < n:
            hi = zero
            lo = zero
            if j < n:
                hi = p[i, j, k]
            if j > 0:
                lo = p[i, j - 1, k]
            v[i, j, k] = v[i, j, k] - (hi - lo)
        if i < n and j < n:
            hi = zero
            lo = zero
            if k < n:
                hi = p[i, j, k]
            if k > 0:
                lo = p[i, j, k - 1]
            w[i, j, k] = w[i, j, k] - (hi - lo)

    _WARP.update(
        advect=advect,
        source=source,
        buoyancy=buoyancy,
        divergence=divergence,
        residual=residual,
        matvec=matvec,
        update=update,
        direction=direction,
        gradient=gradient,
    )


# ---------------------------------------------------------------- phiflow


def phiflow_smoke(n: int, warmup: int, steps: int) -> float:
    from phi.flow import Box, CenteredGrid, Solve, StaggeredGrid, advect, extrapolation, fluid, resample, vec

    box = Box(x=n, y=n, z=n)
    smoke = CenteredGrid(0, extrapolation.BOUNDARY, box, x=n, y=n, z=n)
    temp = CenteredGrid(0, extrapolation.BOUNDARY, box, x=n, y=n, z=n)
    velocity = StaggeredGrid(0, extrapolation.ZERO, box, x=n, y=n, z=n)
    m = max(1, n // 8)
    src = CenteredGrid(
        Box(x=(n / 2 - m, n / 2 + m), y=(n / 2 - m, n / 2 + m), z=(0, max(1, n // 16))),
        extrapolation.BOUNDARY,
        box,
        x=n,
        y=n,
        z=n,
    )
    state = {"v": velocity, "s": smoke, "T": temp, "p": None}

    def step():
        s = state["s"] * (1 - src) + src
        T = state["T"] * (1 - src) + src
        v = state["v"]
        s = advect.semi_lagrangian(s, v, DT)
        T = advect.semi_lagrangian(T, v, DT)
        force = resample((K_B * (T - T_A) - GRAV * s) * vec(x=0, y=0, z=1), to=v)
        v = advect.semi_lagrangian(v, v, DT) + DT * force
        v, p = fluid.make_incompressible(
            v, (), Solve("CG", TOL, 0, x0=state["p"], max_iterations=2000, rank_deficiency=1)
        )
        state.update(v=v, s=s, T=T, p=p)

    return _median_ms(step, warmup, steps)


# ---------------------------------------------------------------- Poisson against pyamg


def poisson(n: int, tol: float = 1e-6, repeats: int = 3) -> dict:
    """steamlab's mgpcg and fft against pyamg-preconditioned CG on steamlab's n^3 system."""
    import scipy.sparse as sp

    from steamlab.api import compose
    from steamlab.core.build import build_run
    from steamlab.kernels.mac import enforce_boundaries, scaled_divergence
    from steamlab.pressure.sor import axis_matrix, grid_axes

    base = [f"grid.shape=[{n},{n},{n}]", "run.progress=false", "render=none", *SMOKE]
    rng = np.random.default_rng(0)
    out = {"size": n, "tol": tol}
    run = build_run(compose(base + ["pressure=mgpcg", f"pressure.tol={tol}", "pressure.warm_start=false"]))
    g = run.grid
    u0, v0, w0 = (rng.standard_normal(a.shape) for a in (run.state.u, run.state.v, run.state.w))
    bx, by, bt = g.codes
    enforce_boundaries(u0, v0, w0, bx, by, bt)
    b = np.zeros(g.shape)
    scaled_divergence(u0, v0, w0, -1.0, b, np.zeros(g.nz))
    axes = grid_axes(g)
    eye = [sp.identity(a[0], format="csr") for a in axes]
    one = [sp.csr_matrix(axis_matrix(*a)) for a in axes]
    A = (
        sp.kron(one[0], sp.kron(eye[1], eye[2]))
        + sp.kron(eye[0], sp.kron(one[1], eye[2]))
        + sp.kron(eye[0], sp.kron(eye[1], one[2]))
    ).tocsr()
    bf = b.ravel()
    nb = float(np.linalg.norm(bf))

    def rel(x):
        return float(np.linalg.norm(bf - A @ x.ravel()) / nb)

    # steamlab mgpcg, solve only
    solver = run.stepper.pressure
    ws = solver.workspace(g)
    p = np.zeros(g.shape)
    times = []
    for _ in range(repeats + 1):
        ws.b[...] = b
        p[...] = 0.0
        t0 = time.perf_counter()
        it, _ = solver.solve(ws, p, float(bf @ bf))
        times.append(time.perf_counter() - t0)
    out.update(mgpcg_solve_ms=1e3 * float(np.median(times[1:])), mgpcg_iterations=int(it), mgpcg_residual=rel(p))
    # steamlab fft, the whole project
    run_f = build_run(compose(base + ["pressure=fft"]))
    fft = run_f.stepper.pressure
    times = []
    pf = np.zeros(g.shape)
    for _ in range(repeats + 1):
        u, v, w = u0.copy(), v0.copy(), w0.copy()
        t0 = time.perf_counter()
        fft.project(g, u, v, w, 1.0, 1.0, pf)
        times.append(time.perf_counter() - t0)
    out.update(fft_project_ms=1e3 * float(np.median(times[1:])), fft_residual=rel(pf))
    try:
        import pyamg
        import scipy.sparse.linalg as spla
    except ImportError as e:
        out["pyamg"] = f"not importable: {e}"
        return out
    t0 = time.perf_counter()
    ml = pyamg.ruge_stuben_solver(A)
    M = ml.aspreconditioner(cycle="V")
    out["pyamg_setup_ms"] = 1e3 * (time.perf_counter() - t0)
    times, its = [], []
    for _ in range(repeats):
        count = [0]

        def cb(_x):
            count[0] += 1  # noqa: B023 (called at once)

        t0 = time.perf_counter()
        try:
            x, info = spla.cg(A, bf, rtol=tol, atol=0.0, M=M, maxiter=500, callback=cb)
        except TypeError:  # scipy < 1.12
            x, info = spla.cg(A, bf, tol=tol, atol=0.0, M=M, maxiter=500, callback=cb)
        times.append(time.perf_counter() - t0)
        its.append(count[0])
    out.update(
        pyamg_solve_ms=1e3 * float(np.median(times)),
        pyamg_iterations=int(its[-1]),
        pyamg_residual=rel(x),
        pyamg_levels=len(ml.levels),
    )
    out["pyamg_over_mgpcg"] = out["pyamg_solve_ms"] / out["mgpcg_solve_ms"]
    out["pyamg_over_fft"] = out["pyamg_solve_ms"] / out["fft_project_ms"]
    return out


# ---------------------------------------------------------------- the table


PEERS = {"taichi": "taichi", "warp": "warp", "phiflow": "phi"}


def smoke_rows(
    sizes, warmup: int, steps: int, full_warmup: int, full_steps: int, only=None, full_overrides=()
) -> list[dict]:
    import importlib.util

    import numba

    threads = numba.get_num_threads()
    rows = []
    for n in sizes:
        row = {"size": n}
        row["steamlab_smoke_ms"] = steamlab_step(n, warmup, steps, SMOKE)
        row["steamlab_smoke_like_ms"] = steamlab_step(n, warmup, steps, SMOKE + LIKE)
        row["steamlab_full_ms"] = steamlab_step(n, full_warmup, full_steps, list(full_overrides))
        for name, mod in PEERS.items():
            if only is not None and name not in only:
                continue
            if importlib.util.find_spec(mod) is None:
                print(f"# {name}: not installed (pip install '.[peers]'); skipped", flush=True)
                row[f"{name}_ms"] = None
                continue
            try:
                fn = {
                    "taichi": lambda: taichi_smoke(n, warmup, steps, threads),  # noqa: B023 (called at once)
                    "warp": lambda: warp_smoke(n, warmup, steps),  # noqa: B023 (called at once)
                    "phiflow": lambda: phiflow_smoke(n, warmup, steps),  # noqa: B023 (called at once)
                }[name]
                row[f"{name}_ms"] = fn()
                if name in LAST_ITERATIONS:
                    row[f"{name}_cg_iterations"] = LAST_ITERATIONS.pop(name)
            except Exception as e:  # a peer that installs but cannot run here is reported, not fatal
                print(f"# {name}: failed at n={n}: {type(e).__name__}: {e}; skipped", flush=True)
                row[f"{name}_ms"] = None
            if row[f"{name}_ms"] is not None:
                row[f"{name}_over_steamlab_like"] = row[f"{name}_ms"] / row["steamlab_smoke_like_ms"]
                row[f"{name}_over_steamlab"] = row[f"{name}_ms"] / row["steamlab_smoke_ms"]
                row[f"{name}_over_steamlab_full"] = row[f"{name}_ms"] / row["steamlab_full_ms"]
        rows.append(row)
    return rows


def main(a) -> dict:
    import json

    from steamlab.bench.timing import header, machine, print_table

    out = {"machine": machine(), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    from steamlab.bench.bandwidth import stream_triad

    out["bandwidth_gb_s"] = stream_triad(a.stream_mb) / 1e9
    print(header(out), flush=True)
    rows = smoke_rows(
        a.sizes,
        a.peer_warmup,
        a.peer_steps,
        a.warmup,
        a.steps,
        only=set(a.only) if getattr(a, "only", None) else None,
        full_overrides=getattr(a, "overrides", ()) or (),
    )
    out["smoke"] = rows
    print(
        "# smoke-only step, median ms (steamlab_smoke: default numerics; _like: semi-Lagrangian + mgpcg tol "
        f"{TOL}; steamlab_full: the steam step with the command's overrides; peer / steamlab_like is the "
        "like-for-like ratio, peer / steamlab_full the peer's smoke step against steamlab's whole steam step)"
    )
    cols = sorted({c for r in rows for c in r}, key=lambda c: (c != "size", c))
    for r in rows:
        for c in cols:
            r.setdefault(c, None)
    print_table(cols, rows)
    if a.poisson_size > 0:
        pz = poisson(a.poisson_size)
        out["poisson"] = pz
        print(f"# Poisson at {a.poisson_size}^3, relative residual {pz['tol']:g} from p = 0")
        for k, v in pz.items():
            print(f"{k}: {v:.4g}" if isinstance(v, float) else f"{k}: {v}")
    print(json.dumps(out, indent=1, default=str))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1, default=str)
    return out
