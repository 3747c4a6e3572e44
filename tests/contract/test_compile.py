"""The first run's compilation: what it reports while it waits (docs/performance.md#start-up)."""

from __future__ import annotations

import numba
import numpy as np

from steamlab.kernels.jit import CompileWatch


def test_the_watch_reports_each_kernel_numba_compiles_and_nothing_it_has_already():
    @numba.njit(cache=False)
    def inner(x):
        return x * 2.0

    @numba.njit(cache=False)
    def outer(a):
        return inner(a[0]) + 1.0

    seen = []
    with CompileWatch(lambda name, done, seconds: seen.append((name, done, seconds))) as w:
        outer(np.ones(3))
        outer(np.ones(3))  # compiled already: no event
    assert [s[0] for s in seen] == ["outer"]  # inner compiles within outer and counts with it
    assert seen[0][1] == 0 and seen[0][2] == 0.0
    assert w.count == 1 and w.seconds > 0.0
    with CompileWatch() as w2:
        outer(np.ones(3))
    assert w2.count == 0
