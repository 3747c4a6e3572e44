"""The compile helper: a first run's second process, which compiles the step's kernels backwards.

numba compiles each kernel the first time it is called, one at a time (a process holds one
compiler lock), so a run on an empty cache spends most of its first minute on one core while
the others wait.  When the run starts compiling, :class:`CompileHelper` starts this module in a
second process on the same config: it builds the run (allocating, writing nothing), renders a
frame, measures the diagnostics and then calls the step's pieces last first
(:meth:`steamlab.core.stepper.Stepper.compile_backwards`).  Both processes compile into numba's
cache (``cache=True`` on every kernel), and numba looks there before compiling, so the run finds
compiled whatever the helper reached first: the two meet in the middle.  The run stops the
helper after its first step, when everything a step calls is compiled.

The helper runs only in a single run (not in a multirun's workers, which share the cores
already), with ``run.compile_helper`` on, on at least two cores, and when its arrays fit beside
the run's (:meth:`CompileHelper._fits`); it runs at a lower priority, with one numba thread,
and ends with the run (or when it dies).  Its results are never read: at worst it costs the
run a little memory for a minute.  docs/performance.md#start-up has the measurements.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

ENV = "STEAMLAB_COMPILE_HELPER"  # "0" turns the helper off; set to "child" inside it


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class CompileHelper:
    """Starts (:meth:`start`, idempotent) and stops (:meth:`stop`) the helper process for ``cfg``."""

    def __init__(self, cfg, enabled: bool = True):
        self.cfg = cfg
        self.enabled = enabled and os.environ.get(ENV, "") not in ("0", "child") and _cores() >= 2
        self.proc: subprocess.Popen | None = None
        self._cfg_file: Path | None = None
        self._tried = False

    def _fits(self) -> bool:
        """The helper's arrays and compiler beside the run's: within ``run.memory_gb`` if set (both
        processes), and within half the memory available now (the run's arrays are out of it)."""
        from steamlab.core.memory import RESERVE, GiB, available_bytes, estimate_bytes

        need = estimate_bytes(self.cfg)["total"] + RESERVE
        budget_gb = float(self.cfg.run.get("memory_gb", 0.0) or 0.0)
        return 2 * need <= available_bytes()[0] and (budget_gb <= 0.0 or 2 * need <= budget_gb * GiB)

    def start(self, *_args) -> None:
        """Start the helper, once, if it is enabled and fits beside the run."""
        if self._tried or not self.enabled:
            return
        self._tried = True
        if not self._fits():
            return
        fd, name = tempfile.mkstemp(prefix="steamlab-helper-", suffix=".yaml")
        with os.fdopen(fd, "w") as f:
            f.write(OmegaConf.to_yaml(self.cfg, resolve=True))
        self._cfg_file = Path(name)
        env = dict(os.environ, **{ENV: "child", "NUMBA_NUM_THREADS": "1"})
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "steamlab.core.warmup", name],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self) -> None:
        """End the helper (if it still runs) and remove its config file."""
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.terminate()
                try:
                    self.proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
        if self._cfg_file is not None:
            self._cfg_file.unlink(missing_ok=True)
            self._cfg_file = None


def _end_with_parent() -> None:
    """Linux: receive SIGTERM when the run that started this process dies (prctl PR_SET_PDEATHSIG)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def warm(cfg) -> list[str]:
    """Build the run of ``cfg`` and call what a run calls in the reverse order: a frame, the
    diagnostics, then the step's pieces backwards, from a small random velocity (so that no
    piece skips its work on a fluid at rest).  Returns the pieces passed over (see
    :meth:`~steamlab.core.stepper.Stepper.compile_backwards`)."""
    from steamlab.core.build import build_run
    from steamlab.core.stepper import StepReport
    from steamlab.records import diagnostics as dg

    run = build_run(cfg)
    st = run.stepper
    w0 = st.initialise()
    dt = float(cfg.run.dt)
    rng = np.random.default_rng(0)
    for a in (run.state.u, run.state.v, run.state.w):  # a divergent velocity, so the projection solves
        a[...] = 1e-3 * rng.standard_normal(a.shape)
    if getattr(run.render, "enabled", False):
        run.render.render(run.grid, run.state.steam, run.state.droplets)
    dg.measure(run.state, run.grid, StepReport(), dg.WaterBudget(w0), cfg.scene, dt)
    return st.compile_backwards(dt)


def main(argv: list[str]) -> int:
    _end_with_parent()
    try:
        os.nice(10)
    except OSError:
        pass
    cfg = OmegaConf.load(argv[0])
    passed = warm(cfg)
    for p in passed:
        print(f"steamlab compile helper: passed over {p}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
