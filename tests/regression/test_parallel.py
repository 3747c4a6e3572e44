"""The whole steam step on more threads: the same numbers, and no arrays allocated per step."""

from __future__ import annotations

import tracemalloc

import numba
import numpy as np
import pytest

from steamlab.core.build import build_run

FIELDS = ("T", "qv", "steam", "p", "u", "v", "w")
SCENE = ["grid.shape=[20,18,24]", "run.progress=false", "render=none"]


def _state_after(compose, steps, threads, extra):
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        run = build_run(compose(SCENE + list(extra)))
        st = run.stepper
        st.initialise()
        for _ in range(steps):
            st.step(0.1)
    finally:
        numba.set_num_threads(old)
    s, d = run.state, run.state.droplets
    return {k: getattr(s, k).copy() for k in FIELDS} | {
        "droplets": np.stack([a[: d.n].copy() for a in (d.x, d.y, d.z, d.vx, d.vy, d.vz, d.m)])
    }


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
@pytest.mark.parametrize("extra", [(), ("pressure=mgpcg", "advection=semi_lagrangian")])
def test_one_and_two_threads_give_the_same_run_bit_for_bit(compose, extra):
    """60 steps of fig3_1 with droplets: every field and every droplet identical on 1 and 2 threads
    (the prange loops write disjoint cells; every reduction sums per-slab partials in slab order)."""
    a = _state_after(compose, 60, 1, extra)
    b = _state_after(compose, 60, 2, extra)
    assert a["droplets"].shape[1] > 20  # the particle stages did work
    for k in a:
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("extra", [(), ("pressure=mgpcg",), ("advection=maccormack", "diffusion=implicit")])
def test_a_step_allocates_no_arrays(compose, extra):
    """After warm-up a step allocates no numpy arrays: the traced peak of five steps stays far
    below one cell array (20 x 18 x 24 float64 = 69 kB; a step's report objects are a few kB)."""
    run = build_run(compose(SCENE + list(extra)))
    st = run.stepper
    st.initialise()
    for _ in range(40):  # droplets exist, every kernel compiled
        st.step(0.1)
    for _ in range(2):  # the first round may still load a kernel from numba's cache (a path first taken)
        tracemalloc.start()
        for _ in range(5):
            st.step(0.1)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    assert run.state.droplets.n > 0
    assert peak < 24_000, peak


LAYER_KEYS = ("OMP_WAIT_POLICY", "NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY")


@pytest.mark.parametrize("given", [None, "ACTIVE"])
def test_waiting_threads_sleep_unless_the_environment_says_otherwise(given):
    """steamlab sets OMP_WAIT_POLICY=PASSIVE before numba starts its OpenMP threads
    (docs/performance.md#sharing); a policy the user exported stays."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in LAYER_KEYS}
    if given:
        env["OMP_WAIT_POLICY"] = given
    code = (
        "import os, numba, numpy as np\n"
        "from steamlab.bench.bandwidth import _triad\n"
        "_triad(np.zeros(64), np.ones(64), np.ones(64), 2.0)\n"
        "print(os.environ['OMP_WAIT_POLICY'], numba.threading_layer())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    policy, layer = out.stdout.split()
    assert policy == (given or "PASSIVE")
    # and the threads are OpenMP's, where numba has that layer, even beside a system libtbb
    # (numba's own order tries TBB first; docs/performance.md#sharing)
    try:
        import numba.np.ufunc.omppool  # noqa: F401
    except ImportError:
        return
    assert layer == "omp"
