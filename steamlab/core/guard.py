"""The blow-up guard: every ``run.check_every`` steps (and at the last) it stops a run whose
fields went non-finite or whose face CFL passed ``run.max_cfl``, with a message that names the
field, the cell, the step and a likely cause; a plugin's refusal mid-step ends the same way."""

from __future__ import annotations

import math

import numpy as np

from steamlab.core.state import State

KEPT = "diagnostics.nc and fields.nc keep every step written before it"


class SimulationError(RuntimeError):
    """The run went unstable; the message names the field, the step and the likely cause."""


def likely_cause(where: str, values: dict, cfg, d_max: float) -> str:
    """The likely causes of a bad step, from the last finite diagnostics and the config (``d_max``:
    the largest diffusion coefficient at the start, Stepper.diffusion_maxima)."""
    hints = []
    if values.get("cfl", 0.0) > 10:
        hints.append(f"CFL {values['cfl']:.3g} is very large: lower run.dt")
    if values.get("pressure_residual", 0.0) > 1e-2:
        hints.append("the pressure solve did not converge (raise pressure.max_iter)")
    if cfg.diffusion.name == "explicit" and not cfg.diffusion.get("substep", True):
        if d_max * float(cfg.run.dt) / float(cfg.grid.h) ** 2 > 1.0 / 6.0:
            hints.append("explicit diffusion past its limit D dt / h^2 = 1/6 (set diffusion.substep=true)")
    if cfg.drag.name == "explicit" and cfg.scene.C_D * cfg.run.dt > 1:
        hints.append("stiff drag with drag=explicit (use drag=exponential)")
    if not hints and where[:2] in ("u ", "v ", "w "):
        hints.append(
            "a body force too strong for run.dt (scene.k_b / scene.rho, scene.epsilon, scene.wind); "
            "try a smaller run.dt"
        )
    if not hints:
        hints.append("a force or source too strong for run.dt; try a smaller run.dt")
    return "; ".join(hints)


def bad_field(state: State) -> str | None:
    """The first non-finite field and cell, in the order of the step (a bad velocity spreads into
    everything it advects), or None."""
    for name, arr in (
        ("u", state.u),
        ("v", state.v),
        ("w", state.w),
        ("pressure", state.p),
        ("temperature", state.T),
        ("vapor", state.qv),
        ("steam", state.steam),
    ):
        if not np.isfinite(arr).all():
            k, j, i = np.argwhere(~np.isfinite(arr))[0]
            return f"{name} at cell (k={k}, j={j}, i={i})"
    d = state.droplets
    if not (np.isfinite(d.vx[: d.n]).all() and np.isfinite(d.x[: d.n]).all() and np.isfinite(d.m[: d.n]).all()):
        return "droplet positions/velocities"
    return None


class Guard:
    """Checks a run every ``check_every`` steps and at its last; raises SimulationError."""

    # the diagnostics that must stay finite
    WATCHED = ("vapor_mass", "steam_mass", "kinetic_energy", "temperature_mean")

    def __init__(self, cfg, state: State, d_max: float):
        self.cfg = cfg
        self.state = state
        self.d_max = d_max  # the largest diffusion coefficient, for the likely causes
        self.check_every = int(cfg.run.check_every)
        self.max_cfl = float(cfg.run.max_cfl)
        self.last = int(cfg.run.steps)

    def due(self, n: int) -> bool:
        return n % self.check_every == 0 or n == self.last

    def check(self, n: int, values: dict) -> None:
        bad = [k for k in self.WATCHED if not math.isfinite(values[k])]
        if bad:
            raise self.unstable(n, bad_field(self.state) or bad[0], values)
        if self.max_cfl and values["cfl"] > self.max_cfl:
            raise self.blown_up(n, values)

    def step_failed(self, n: int, exc: Exception, values: dict) -> SimulationError:
        """The error for a step that raised: a plugin's refusal with finite fields, else instability."""
        where = bad_field(self.state)
        if where is None:  # a plugin refused this step (a CFL or stability bound) with finite fields
            return SimulationError(f"run stopped at step {n} (t={self.state.time:.4g}): {exc}. {KEPT}.")
        return self.unstable(n, where, values, f" ({exc})")

    def unstable(self, n: int, where: str, values: dict, extra: str = "") -> SimulationError:
        cause = likely_cause(where, values, self.cfg, self.d_max)
        return SimulationError(
            f"run went unstable at step {n} (t={self.state.time:.4g}): non-finite {where}; likely cause: "
            f"{cause}. {KEPT}.{extra}"
        )

    def blown_up(self, n: int, values: dict) -> SimulationError:
        s = self.state
        name, arr = max((("u", s.u), ("v", s.v), ("w", s.w)), key=lambda c: float(np.abs(c[1]).max()))
        k, j, i = np.unravel_index(int(np.argmax(np.abs(arr))), arr.shape)
        # the CFL is the symptom here, not a cause
        hint = likely_cause(name + " ", {**values, "cfl": 0.0}, self.cfg, self.d_max)
        cfl = values["cfl"]
        return SimulationError(
            f"run blew up at step {n} (t={s.time:.4g}): face CFL {cfl:.3g} > run.max_cfl={self.max_cfl:g}, "
            f"the fastest face {name} at (k={k}, j={j}, i={i}) moves {cfl:.3g} cells per step; likely cause: "
            f"{hint}. {KEPT} (this one included)."
        )
