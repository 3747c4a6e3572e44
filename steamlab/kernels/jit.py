"""The single place where numba options are set.

``cache=True`` so a second run does not compile again; ``fastmath`` stays off so
that NaN and Inf propagate (the NaN guard relies on it) and results do not depend on
reassociation; ``parallel`` is per kernel.  Kernels that use ``prange`` only write
disjoint cells, so their results do not depend on the thread count.

``inline="always"`` (numba-IR inlining) is for the helpers that take arrays and are
called from a ``prange`` body (stencil rows, the back-trace's row loop): numba marks the
parallel region's arrays ``noalias`` but not a called function's, so inlined they run about
twice as fast (the walls-only trilinear samplers, measured, run as fast left to LLVM).
It costs compile time steeply when it nests, so helpers of scalars only (index
clamping, limiters, hashes, the saturation law) are plain ``@jit`` functions that LLVM
inlines by itself, at the same speed: 27 of them inlined by numba had taken the cold
compile of the default run from about 80 s to 113 s (docs/performance.md#start-up).

numba's threads are OpenMP's wherever numba has that layer (``NUMBA_THREADING_LAYER_PRIORITY``
"omp tbb workqueue" unless the environment sets it): numba's own order puts TBB first, and a
system libtbb (Debian's Blender brings one) then took every kernel 50-200 times longer in a
long multirun on 2 cores (docs/performance.md#sharing).  Threads waiting at the end of a
parallel region sleep at once rather than spin (``OMP_WAIT_POLICY=PASSIVE`` unless the
environment sets it; read by the OpenMP runtime when numba first starts its threads), so a
run beside another busy process leaves that process its cores and is not held up by its own
spinning threads.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402  (after the wait policy, which the OpenMP runtime reads when it starts)
from numba.core import event  # noqa: E402

if "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:  # read when numba first launches its threads
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]


def jit(fn=None, *, parallel: bool = False, inline: str = "never"):
    """``numba.njit`` with steamlab's options; use as ``@jit`` or ``@jit(parallel=True)``."""

    def wrap(f):
        return numba.njit(cache=True, fastmath=False, parallel=parallel, nogil=True, inline=inline)(f)

    if fn is not None:
        return wrap(fn)
    return wrap


class CompileWatch(event.Listener):
    """While active (``with CompileWatch(callback):``), ``callback(name, done, seconds)`` is called as
    numba starts compiling each kernel (``name``; ``done`` kernels finished so far, ``seconds`` since
    the first began), so that a first run, which compiles for a minute or more before its first
    step, shows what it is doing.  Kernels a kernel calls count with it; a kernel loaded from
    numba's cache is not compiled.  Afterwards ``count`` and ``seconds`` say what was compiled."""

    def __init__(self, callback=None):
        self.callback = callback
        self.count = 0
        self.seconds = 0.0
        self._depth = 0
        self._t0 = None
        self._started = 0.0

    def __enter__(self):
        event.register("numba:compile", self)
        return self

    def __exit__(self, *exc):
        event.unregister("numba:compile", self)
        return False

    def on_start(self, ev) -> None:
        self._depth += 1
        if self._depth == 1:
            now = time.perf_counter()
            self._t0 = now if self._t0 is None else self._t0
            self._started = now
            if self.callback is not None:
                self.callback(ev.data["dispatcher"].py_func.__name__, self.count, now - self._t0)

    def on_end(self, ev) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.count += 1
            self.seconds += time.perf_counter() - self._started
