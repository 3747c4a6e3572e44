"""The validation study (``experiments/validation.yaml``): each case measured against its analytic value.

A case is ``conf/validation/NAME.yaml``: a scene (``conf/scene/validation_*.yaml``), the grid and run
length it is measured at, and ``case.name: NAME``, the key of its entry in :data:`CASES`. An entry is
a :class:`Case`, a list of :class:`Check`: each one measures a value from the job's files
(``diagnostics.nc``, ``fields.nc``, ``checkpoints/``, through :class:`CaseRun`), states the analytic
value and a tolerance, and passes when |measured - analytic| <= tolerance (``rule="abs"``) or
<= tolerance x |analytic| (``rule="rel"``). ``steamlab-collect`` writes, per check, the measured
value, the analytic one, the tolerance, pass or fail, and the grid into ``report.md``, and per job
the case and whether all its checks passed into ``summary.csv``.

Another case (a Rayleigh-Benard growth rate, say) is a new conf/validation file, its name in the
sweep of experiments/validation.yaml, and ``CASES["name"] = Case(description, [Check(...)])`` here
or in the module that measures it (imported before collection).

The cases (docs/studies.md#validation):

- ``zalesak``: the vapour after the run against Zalesak's disk turned by omega t (the exact solution
  in a rigid rotation), as the L1 error sum |q - q_exact| / sum q_exact; its mass and bounds;
- ``settling``: the droplets' mean velocity at the end against the air's plus the terminal slip
  (|g| / C_D)^(1 / beta) along g, where drag (2.10)-(2.11) balances gravity;
- ``taylor_green``, ``taylor_green_viscous``: the kinetic energy at the end over that of the first
  step against exp(-2 nu (k_a^2 + k_b^2) (t - t_1)) (1 for the inviscid vortex; the viscous one has
  free-slip walls, scene.walls);
- ``blob``: the steam mass at ``BLOB_STEP`` against the saturation adjustment of the fields at t = 0
  (per cell: q_v0 - c = q_s(T_0 + Q c), solved by Newton's method), the largest water-budget error
  and the change of the liquid-water temperature sum(T) h^3 - Q m_droplets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Callable

import numpy as np
import xarray as xr


@dataclass
class Check:
    """One measured quantity of a case: ``measure(run) -> (measured, analytic)``, its tolerance and rule."""

    name: str
    measure: Callable[[CaseRun], tuple[float, float]]
    tol: float | Callable[[CaseRun], float]  # or a function of the job (a tolerance per scheme)
    rule: str = "abs"  # abs: |m - a| <= tol; rel: |m - a| <= tol |a|
    note: str = ""  # where the tolerance comes from

    def tolerance(self, run: CaseRun) -> float:
        return float(self.tol(run) if callable(self.tol) else self.tol)

    def passed(self, measured: float, analytic: float, tol: float | None = None) -> bool:
        if not (math.isfinite(measured) and math.isfinite(analytic)):
            return False
        tol = self.tol if tol is None else tol
        bound = tol * abs(analytic) if self.rule == "rel" else tol
        return abs(measured - analytic) <= bound


@dataclass
class Case:
    description: str
    checks: list[Check] = field(default_factory=list)


class CaseRun:
    """One job of the study: its composed config and its files, read when first asked for."""

    def __init__(self, job):
        import yaml
        from omegaconf import OmegaConf

        self.job = job
        self.path = Path(job.path)
        f = self.path / ".hydra" / "config.yaml"
        self.cfg = OmegaConf.create(yaml.safe_load(f.read_text()) if f.exists() else {})

    @property
    def case(self) -> str:
        c = self.cfg.get("case") or {}
        return str(c.get("name") or self.job.name)

    @cached_property
    def grid(self):
        from steamlab.core.grid import MacGrid

        g = self.cfg.grid
        return MacGrid.from_shape(list(g.shape), float(g.h), str(g.sides), str(g.top))

    @property
    def scene(self):
        return self.cfg.scene

    @cached_property
    def diagnostics(self) -> xr.Dataset:
        with xr.open_dataset(self.path / "diagnostics.nc", decode_timedelta=False) as ds:
            return ds.load()

    @cached_property
    def fields(self) -> xr.Dataset:
        with xr.open_dataset(self.path / "fields.nc", decode_timedelta=False) as ds:
            return ds.load()

    def checkpoint(self) -> dict:
        """The last checkpoint's arrays (steamlab.records.checkpoint)."""
        found = sorted((self.path / "checkpoints").glob("step_*[0-9].npz"))
        if not found:
            raise FileNotFoundError(f"{self.path}: no checkpoints/step_*.npz (set output.checkpoint_every)")
        with np.load(found[-1]) as z:
            return {k: z[k] for k in z.files}


# ------------------------------------------------------------------------------------------------ zalesak


def _zalesak_scalar(run: CaseRun):
    """(fields.nc variable, background, shape spec) of the scene's slotted-disk scalar."""
    init = run.scene.initial
    if init.qv.shape == "zalesak":
        return "vapor", float(run.scene.qv_ambient), init.qv
    if init.T.shape == "zalesak":
        return "temperature", float(run.scene.T_a), init.T
    raise ValueError(f"{run.job.name}: the scene has no zalesak initial field")


def zalesak_l1(run: CaseRun) -> tuple[float, float]:
    """L1 error of the last snapshot against the disk turned by omega t about the rotation's centre."""
    from steamlab.physics.initial import zalesak

    var, bg, spec = _zalesak_scalar(run)
    f = run.fields
    vel = run.scene.initial.velocity
    t = float(f["time"].values[-1])
    exact = zalesak(spec, run.grid, angle=float(vel.omega) * t, about=list(vel.centre))
    q = f[var].values[-1] - bg
    return float(np.abs(q - exact).sum() / np.abs(exact).sum()), 0.0


def zalesak_mass(run: CaseRun) -> tuple[float, float]:
    """Relative change of the scalar's total between the first and the last snapshot."""
    var, bg, _ = _zalesak_scalar(run)
    f = run.fields[var].values
    first, last = float((f[0] - bg).sum()), float((f[-1] - bg).sum())
    return abs(last - first) / abs(first), 0.0


def zalesak_bounds(run: CaseRun) -> tuple[float, float]:
    """How far the last snapshot leaves [0, amplitude] (0: no new extrema)."""
    var, bg, spec = _zalesak_scalar(run)
    q = run.fields[var].values[-1] - bg
    return float(max(0.0, -q.min(), q.max() - float(spec.amplitude))), 0.0


# ------------------------------------------------------------------------------------------------ settling


def _terminal(run: CaseRun) -> np.ndarray:
    """The air's velocity (a held uniform wind, else rest) plus the terminal slip along g:
    C_D |s|^beta = |g|, the fixed point of dv/dt = -C_D |v - u|^(beta - 1) (v - u) + g."""
    sc = run.scene
    g = np.asarray(list(sc.gravity), dtype=float)
    gn = float(np.linalg.norm(g))
    slip = (gn / float(sc.C_D)) ** (1.0 / float(sc.beta)) * g / gn if gn else np.zeros(3)
    vel = sc.initial.velocity
    air = np.asarray(list(vel.velocity), dtype=float) if vel.shape == "uniform" else np.zeros(3)
    return air + slip


def settling_vz(run: CaseRun) -> tuple[float, float]:
    """Mean vertical droplet velocity at the last checkpoint against the terminal one."""
    ck = run.checkpoint()
    return float(np.mean(ck["droplet_vz"])), float(_terminal(run)[2])


def settling_vx(run: CaseRun) -> tuple[float, float]:
    """Mean x droplet velocity at the last checkpoint against the wind's (the slip along x relaxes to 0)."""
    ck = run.checkpoint()
    return float(np.mean(ck["droplet_vx"])), float(_terminal(run)[0])


def settling_count(run: CaseRun) -> tuple[float, float]:
    """Droplets alive at the end against those released."""
    ck = run.checkpoint()
    released = sum(int(np.prod(list(d.count))) for d in run.scene.droplets)
    return float(ck["droplet_vz"].size), float(released)


# ------------------------------------------------------------------------------------------------ taylor-green


def taylor_green_energy(run: CaseRun) -> tuple[float, float]:
    """E(t_end) / E(t_1) from diagnostics.nc against exp(-2 nu k^2 (t_end - t_1))."""
    d = run.diagnostics
    ke, t = d["kinetic_energy"].values, d["time"].values
    spec = run.scene.initial.velocity
    ext = dict(zip("xyz", run.grid.extent))
    k2 = sum((math.pi * int(m) / ext[ax]) ** 2 for ax, m in zip(spec.plane, spec.modes))
    nu = float(run.scene.nu) if run.scene.terms.viscosity else 0.0
    return float(ke[-1] / ke[0]), math.exp(-2.0 * nu * k2 * float(t[-1] - t[0]))


def velocity_advection_tolerance(run: CaseRun) -> float:
    """The Taylor-Green tolerance of the run's velocity advection: first-order semi-Lagrangian (every
    plugin's before advection.velocity) or a second-order scheme."""
    adv = run.cfg.get("advection") or {}
    first_order = adv.get("velocity", "semi_lagrangian") == "semi_lagrangian"
    return 0.05 if first_order else 0.002


def max_divergence(run: CaseRun) -> tuple[float, float]:
    """The largest |div v| after the projection over the run."""
    return float(np.nanmax(run.diagnostics["divergence_max"].values)), 0.0


# ------------------------------------------------------------------------------------------------ blob

BLOB_STEP = 10  # the step at which the blob's condensed mass is compared (alpha dt = 1: adjusted by then)


def saturation_adjustment(T0: np.ndarray, qv0: np.ndarray, scene, iterations: int = 50) -> np.ndarray:
    """Per cell, the condensed density c >= 0 with q_v0 - c = q_s(T0 + Q c) (2.9), or 0 where the air
    is under-saturated: the state a closed parcel reaches by condensing at fixed total water and
    liquid-water temperature. Newton's method on numpy arrays (dq_s/dT by a central difference)."""
    from steamlab.physics.saturation import law_code, saturation_density_np

    law = law_code(str(scene.saturation))
    S = (float(scene.S_a), float(scene.S_b), float(scene.S_s))
    Q = float(scene.Q) if scene.terms.latent_heat else 0.0

    def qs(T):
        return saturation_density_np(T, *S, law=law)

    c = np.maximum(qv0 - qs(T0), 0.0)
    active = c > 0
    for _ in range(iterations):
        T = T0 + Q * c
        eps = 1e-6 * np.maximum(np.abs(T), 1.0)
        dqs = (qs(T + eps) - qs(T - eps)) / (2 * eps)
        f = qv0 - c - qs(T)
        c = np.where(active, c - f / (-1.0 - Q * dqs), 0.0)
    return np.maximum(c, 0.0)


def blob_condensed(run: CaseRun) -> tuple[float, float]:
    """steam_mass at BLOB_STEP (diagnostics.nc) against the summed saturation adjustment of t = 0."""
    f, d = run.fields, run.diagnostics
    c = saturation_adjustment(f["temperature"].values[0], f["vapor"].values[0], run.scene)
    at = np.flatnonzero(d["step"].values == BLOB_STEP)
    measured = float(d["steam_mass"].values[at[0]]) if at.size else math.nan
    return measured, float(c.sum()) * run.grid.cell_volume


def water_budget(run: CaseRun) -> tuple[float, float]:
    """The largest |water_budget_error| over the run."""
    return float(np.nanmax(np.abs(run.diagnostics["water_budget_error"].values))), 0.0


def liquid_water_temperature(run: CaseRun) -> tuple[float, float]:
    """Relative change of sum(T) h^3 - Q m_droplets from t = 0 (fields.nc) to the last step (diagnostics):
    phase change moves heat between T and the droplets (T += Q C_s), advection and diffusion keep it."""
    f, d, g = run.fields, run.diagnostics, run.grid
    Q = float(run.scene.Q) if run.scene.terms.latent_heat else 0.0
    first = (
        float(f["temperature"].values[0].sum()) * g.cell_volume - Q * float(f["steam"].values[0].sum()) * g.cell_volume
    )
    last = float(d["temperature_mean"].values[-1]) * g.ncells * g.cell_volume - Q * float(d["steam_mass"].values[-1])
    return abs(last - first) / abs(first), 0.0


CASES: dict[str, Case] = {
    "zalesak": Case(
        "Zalesak's slotted disk after one revolution in a held rigid rotation",
        [
            Check(
                "L1 error against the exact disk",
                zalesak_l1,
                0.65,
                note="advection=muscl at 100^2 (measured 0.575; 0.756 at 50^2, 0.327 at 200^2)",
            ),
            Check("relative change of the disk's mass", zalesak_mass, 1e-12, note="a conservative (flux-form) scheme"),
            Check("overshoot outside [0, 1]", zalesak_bounds, 1e-12, note="a TVD scheme makes no new extrema"),
        ],
    ),
    "settling": Case(
        "droplets at the drag law's terminal velocity in a held uniform wind",
        [
            Check(
                "mean vertical droplet velocity", settling_vz, 1e-6, rule="rel", note="30 time units: e^-33 of the slip"
            ),
            Check("mean x droplet velocity (the wind's)", settling_vx, 1e-6, note="the slip along x relaxed"),
            Check("droplets alive at the end", settling_count, 0.0, note="none lost (no phase change, a lid)"),
        ],
    ),
    "taylor_green": Case(
        "an inviscid Taylor-Green vortex keeps its kinetic energy",
        [
            Check(
                "E(t) / E(t_1), kinetic energy kept",
                taylor_green_energy,
                velocity_advection_tolerance,
                note="at 128 cells per wavelength: 0.05 for the first-order semi-Lagrangian velocity advection "
                "(measured 2.1% lost), 0.002 for a second-order advection.velocity",
            ),
            Check("largest divergence after the projection", max_divergence, 1e-10, note="round-off"),
        ],
    ),
    "taylor_green_viscous": Case(
        "a viscous Taylor-Green vortex decays at exp(-2 nu k^2 t) between free-slip walls",
        [
            Check(
                "E(t) / E(t_1) against exp(-2 nu k^2 (t - t_1))",
                taylor_green_energy,
                0.005,
                rule="rel",
                note="U = 0.01: the advection's dissipation ~1% of nu; the Laplacian's (k h)^2 / 12",
            ),
            Check("largest divergence after the projection", max_divergence, 1e-10, note="round-off"),
        ],
    ),
    "blob": Case(
        "a supersaturated blob condenses to its saturation-adjusted state in a closed box",
        [
            Check(
                f"steam mass at step {BLOB_STEP} against the saturation adjustment",
                blob_condensed,
                0.01,
                rule="rel",
                note="whole droplets of scene.particle_mass, the blob's first rise and diffusion",
            ),
            Check("largest |water_budget_error|", water_budget, 1e-12, note="closed box: round-off"),
            Check("relative change of sum(T) h^3 - Q m", liquid_water_temperature, 1e-12, note="round-off"),
        ],
    ),
}


def case_rows(run: CaseRun) -> list[dict]:
    """Every check of the job's case, measured; one row each (a failed measurement is a failed row)."""
    grid = "x".join(str(int(n)) for n in run.cfg.grid.shape) if "grid" in run.cfg else ""
    base = {"job": run.job.name, "case": run.case, "grid": grid, "status": run.job.status}
    if run.case not in CASES:
        return [
            dict(
                base,
                check="(no entry in CASES)",
                measured=math.nan,
                analytic=math.nan,
                tol=math.nan,
                rule="",
                passed=False,
                note="",
                error=f"no validation case {run.case!r}",
            )
        ]
    rows = []
    for c in CASES[run.case].checks:
        row = dict(base, check=c.name, tol=math.nan, rule=c.rule, note=c.note, error="")
        try:
            row["tol"] = tol = c.tolerance(run)
            if run.job.status != "completed":
                raise RuntimeError(f"the job is {run.job.status}: {run.job.error}")
            m, a = c.measure(run)
            row.update(measured=m, analytic=a, passed=c.passed(m, a, tol))
        except Exception as exc:  # noqa: BLE001  (reported in the row, never hidden)
            row.update(measured=math.nan, analytic=math.nan, passed=False, error=f"{type(exc).__name__}: {exc}")
        rows.append(row)
    return rows


def _g(x) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.4g}"


def validation_report(rows: list[dict], runs: list[CaseRun]) -> str:
    """report.md: one row per check, then the verdict."""
    lines = [
        "# Validation study: each case against its analytic value",
        "",
        "A check passes when |measured - analytic| <= tolerance (rel: tolerance x |analytic|). Grid: nx x ny x nz.",
        "",
        "| case | grid | check | measured | analytic | tolerance | result | tolerance from |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        tol = _g(r["tol"]) + (" (rel)" if r["rule"] == "rel" else "")
        result = "PASS" if r["passed"] else "FAIL" + (f": {r['error']}" if r["error"] else "")
        lines.append(
            f"| {r['case']} | {r['grid']} | {r['check']} | {_g(r['measured'])} | {_g(r['analytic'])} | {tol} "
            f"| {result} | {r['note']} |"
        )
    cases = sorted({r["case"] for r in rows})
    failed = sorted({r["case"] for r in rows if not r["passed"]})
    lines += [
        "",
        f"{len(cases) - len(failed)} of {len(cases)} cases pass every check"
        + ("." if not failed else f"; failing: {', '.join(failed)}."),
    ]
    numerics = sorted(
        {f"advection={r.cfg.advection.name}, pressure={r.cfg.pressure.name}" for r in runs if "advection" in r.cfg}
    )
    if numerics:
        lines.append("Numerics: " + "; ".join(numerics) + ".")
    return "\n".join(lines) + "\n"


def validation_collect(table, ds, jobs, sweep_dir):
    """steamlab-collect's hook for the validation study: per job its case and verdict, and report.md."""
    runs = [CaseRun(j) for j in jobs]
    rows = [r for run in runs for r in case_rows(run)]
    by_job: dict[str, list[dict]] = {}
    for r in rows:
        by_job.setdefault(r["job"], []).append(r)
    table = table.copy()
    table["case"] = [by_job.get(j, [{}])[0].get("case", "") for j in table["job"]]
    table["checks_passed"] = [sum(r["passed"] for r in by_job.get(j, [])) for j in table["job"]]
    table["checks"] = [len(by_job.get(j, [])) for j in table["job"]]
    table["passed"] = [bool(by_job.get(j)) and all(r["passed"] for r in by_job[j]) for j in table["job"]]
    if ds.sizes.get("run", 0):
        ok = dict(zip(table["job"], table["passed"]))
        ds = ds.assign_coords(passed=("run", np.array([bool(ok.get(str(r), False)) for r in ds["run"].values])))
    return table, ds, validation_report(rows, runs)


# cases measured by their own modules (imported here, so before any collection)
from steamlab.studies.rayleigh_benard import validation_cases as _rayleigh_benard_cases  # noqa: E402

CASES.update(_rayleigh_benard_cases())  # rayleigh_benard_free, rayleigh_benard_rigid (docs/numerics.md#rayleigh-benard)
