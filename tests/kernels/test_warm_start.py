"""The extrapolated warm start of the iterative pressure solvers (docs/numerics.md#warm-start)."""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.core.build import build_run
from steamlab.kernels.mac import SERIAL_CELLS, extrapolate_in_time
from steamlab.records.checkpoint import load_checkpoint, restore, save_checkpoint


@pytest.mark.parametrize("shape", [(3, 4, 5), (24, 20, 18)])  # the serial and the parallel driver
def test_extrapolation_is_two_p_minus_the_previous_and_shifts_the_history(shape):
    assert (np.prod(shape) <= SERIAL_CELLS) == (shape == (3, 4, 5))
    rng = np.random.default_rng(7)
    p, q = rng.standard_normal(shape), rng.standard_normal(shape)
    p0, q0 = p.copy(), q.copy()
    # against numpy's IEEE arithmetic: 2 p - q, and p kept as the new history
    extrapolate_in_time(p, q)
    np.testing.assert_array_equal(p, 2.0 * p0 - q0)
    np.testing.assert_array_equal(q, p0)
    # no history (q = p): p comes back to the last bit
    p, q = p0.copy(), p0.copy()
    extrapolate_in_time(p, q)
    np.testing.assert_array_equal(p, p0)


def _steps(cfg, n):
    run = build_run(cfg)
    run.stepper.initialise()
    dt = float(cfg.run.dt)
    reps = [run.stepper.step(dt) for _ in range(n)]
    return run, reps


@pytest.mark.parametrize("pressure", ["mgpcg", "mic0"])
def test_extrapolated_warm_start_saves_iterations_at_the_same_tolerance(compose, pressure):
    """A smooth plume's pressure changes nearly linearly from step to step: starting CG from
    2 p^n - p^(n-1) leaves a smaller residual than p^n, so fewer iterations reach the same tol."""
    base = ["grid.shape=[24,24,24]", "run.progress=false", "render=none", f"pressure={pressure}"]
    its = {}
    for on in (True, False):
        cfg = compose([*base, f"pressure.extrapolate={str(on).lower()}"])
        run, reps = _steps(cfg, 40)
        assert (run.state.p_prev is not None) == on
        tol = float(cfg.pressure.tol)
        assert all(r.pressure.converged and r.pressure.residual <= tol for r in reps)
        its[on] = np.mean([r.pressure.iterations for r in reps[20:]])
    assert its[True] < 0.8 * its[False], its


def test_no_history_is_held_for_the_exact_solver(compose):
    run = build_run(compose(["grid.shape=[8,8,8]", "run.progress=false", "render=none"]))
    assert run.stepper.extrapolate is False and run.state.p_prev is None


def test_a_resumed_run_keeps_the_history_and_its_bits(compose, tmp_path):
    """The checkpoint holds p_prev, so a resumed mgpcg run takes the warm start the
    uninterrupted run took, and continues bit for bit."""
    cfg = compose(["grid.shape=[16,12,20]", "run.progress=false", "render=none", "pressure=mgpcg"])
    dt = float(cfg.run.dt)
    a, _ = _steps(cfg, 12)
    save_checkpoint(tmp_path, a.state, {"W0": 0.0}, "")
    held = a.state.p_prev.copy()
    for _ in range(6):
        a.stepper.step(dt)
    b = build_run(cfg)
    b.stepper.initialise()
    restore(b.state, load_checkpoint(tmp_path))
    np.testing.assert_array_equal(b.state.p_prev, held)  # the history restored, not p
    assert not np.array_equal(held, b.state.p)
    for _ in range(6):
        b.stepper.step(dt)
    for k in ("p", "u", "v", "w", "T", "qv"):
        np.testing.assert_array_equal(getattr(a.state, k), getattr(b.state, k), err_msg=k)
