"""Studies' claims as measured pass/fail statements, and the convection-onset rule.

A study is an experiment (``experiments/NAME.yaml``) that sets ``study: NAME``;
``steamlab-collect`` then evaluates ``CLAIMS[NAME]`` on the collected ``sweep.nc``
and writes ``report.md``.

Pass rule, for every claim: it holds for the mean over the seeds, and in at least 80%
of the seeds taken one at a time (a comparison of two scenes pairs runs by seed).
Values are reported as mean ± standard deviation [min, max] over the seeds.

Onset step (``onset_step``): the first step at which ``circulation_index`` exceeds
``ONSET_THRESHOLD`` (0.05, i.e. 5% of the horizontal kinetic energy in the
domain-filling, layer-mean flow) and stays above it for the next ``ONSET_HOLD`` (20)
steps; NaN when that never happens.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import xarray as xr

ONSET_THRESHOLD = 0.05
ONSET_HOLD = 20
SEED_SHARE = 0.8
UNIFORM_RADIUS = (np.sqrt(2.0) + np.arcsinh(1.0)) / 6.0


def onset_step(
    index: np.ndarray, steps: np.ndarray, threshold: float = ONSET_THRESHOLD, hold: int = ONSET_HOLD
) -> float:
    """The first step from which ``index`` stays above ``threshold`` for ``hold`` more steps."""
    above = np.asarray(index) > threshold
    n = len(above)
    best = np.nan
    streak = 0
    for i in range(n):
        streak = streak + 1 if above[i] else 0
        if streak == hold + 1:
            best = float(steps[i - hold])
            break
    return best


def onset_steps(ds: xr.Dataset) -> xr.DataArray:
    """``onset_step`` of every run of a sweep dataset (dimension ``run``)."""
    steps = ds["step"].values
    vals = [onset_step(ds["circulation_index"].sel(run=r).values, steps) for r in ds["run"].values]
    da = xr.DataArray(np.array(vals, dtype=float), dims=("run",), coords={"run": ds["run"]})
    da.attrs = {
        "long_name": f"convection onset step: circulation_index > {ONSET_THRESHOLD} for "
        f"{ONSET_HOLD + 1} consecutive steps",
        "units": "1",
    }
    return da


def window_mean(ds: xr.Dataset, var: str, lo: int, hi: int) -> xr.DataArray:
    """Per-run mean of ``var`` over steps lo..hi (inclusive)."""
    return ds[var].where((ds["step"] >= lo) & (ds["step"] <= hi)).mean("step")


def after_first_steam(ds: xr.Dataset, var: str, n: int = 20) -> xr.DataArray:
    """Per-run mean of ``var`` over the ``n`` steps after the steam first appears (NaN if never)."""
    out = []
    for r in ds["run"].values:
        d = ds.sel(run=r)
        has = np.flatnonzero(np.nan_to_num(d["steam_mass"].values) > 0)
        out.append(float(np.nanmean(d[var].values[has[0] : has[0] + n])) if has.size else np.nan)
    return xr.DataArray(out, dims=("run",), coords={"run": ds["run"]})


@dataclass
class Claim:
    key: str
    text: str
    metric: str
    measure: Callable[[xr.Dataset], xr.DataArray]  # a value per run
    left: str  # scene of the left side
    op: str  # ">" or "<"
    right: str | float  # a scene, or a constant
    right_measure: Callable[[xr.Dataset], xr.DataArray] | None = None


def _by_scene(ds: xr.Dataset, values: xr.DataArray, scene: str) -> dict:
    sel = ds["scene"].values == scene
    seeds = ds["seed"].values[sel] if "seed" in ds.coords else np.arange(sel.sum())
    return {str(s): float(v) for s, v in zip(seeds, values.values[sel])}


def _fmt(vals) -> str:
    a = np.array(list(vals), dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return "n/a"
    return f"{a.mean():.4g} ± {a.std():.2g} [{a.min():.4g}, {a.max():.4g}]"


def evaluate(ds: xr.Dataset, claims: list[Claim]) -> list[dict]:
    """Each claim's measured sides, the share of seeds where it holds, and pass/fail."""
    ds = ds.where(ds["status"] == "completed", drop=True) if "status" in ds.coords else ds
    rows = []
    for c in claims:
        lv = _by_scene(ds, c.measure(ds), c.left)
        if isinstance(c.right, str):
            rv = _by_scene(ds, (c.right_measure or c.measure)(ds), c.right)
        else:
            rv = {s: float(c.right) for s in lv}
        seeds = sorted(set(lv) & set(rv))
        cmp = (lambda a, b: a > b) if c.op == ">" else (lambda a, b: a < b)
        held = [cmp(lv[s], rv[s]) for s in seeds if np.isfinite(lv[s]) and np.isfinite(rv[s])]
        lm = np.nanmean(list(lv.values())) if lv else np.nan
        rm = np.nanmean(list(rv.values())) if rv else np.nan
        share = float(np.mean(held)) if held else 0.0
        ok = bool(held) and cmp(lm, rm) and share >= SEED_SHARE
        rows.append(
            {
                "claim": c.key,
                "text": c.text,
                "metric": c.metric,
                "left": f"{c.left}: {_fmt(lv.values())}",
                "op": c.op,
                "right": (f"{c.right}: {_fmt(rv.values())}" if isinstance(c.right, str) else f"{c.right:.4g}"),
                "seeds": len(held),
                "share": share,
                "pass": ok,
            }
        )
    return rows


def _table3_1() -> list[Claim]:
    late = lambda v, lo, hi: lambda ds: window_mean(ds, v, lo, hi)  # noqa: E731
    return [
        Claim(
            "roll_develops",
            "fig3_1: a domain-filling convection roll develops after about 300 steps "
            "(circulation index over steps 300-600 above its value over 100-250)",
            "circulation_index",
            late("circulation_index", 300, 600),
            "fig3_1",
            ">",
            "fig3_1",
            late("circulation_index", 100, 250),
        ),
        Claim(
            "lopsided",
            "fig3_1: the plume turns lopsided after about 300 steps (plume asymmetry over "
            "300-600 above its value over 100-250)",
            "plume_asymmetry",
            late("plume_asymmetry", 300, 600),
            "fig3_1",
            ">",
            "fig3_1",
            late("plume_asymmetry", 100, 250),
        ),
        Claim(
            "rho5_symmetric",
            "fig3_2 (rho = 5) stays more symmetric than fig3_1 past step 500",
            "plume_asymmetry",
            late("plume_asymmetry", 500, 600),
            "fig3_2",
            "<",
            "fig3_1",
        ),
        Claim(
            "rho5_more_steam",
            "fig3_2 (rho = 5) makes more steam rise than fig3_1",
            "steam_mass",
            late("steam_mass", 300, 600),
            "fig3_2",
            ">",
            "fig3_1",
        ),
        Claim(
            "vapour_more_steam",
            "fig3_3 makes more steam than fig3_1 (Table 3.1 also changes T_a: confounded)",
            "steam_mass",
            late("steam_mass", 300, 600),
            "fig3_3",
            ">",
            "fig3_1",
        ),
        Claim(
            "vapour_more_steam_fair",
            "fig3_3 makes more steam than fig3_3 with bottom vapour 0.5 + 1.0 noise "
            "(fig3_3_lowvapour: only the bottom vapour differs)",
            "steam_mass",
            late("steam_mass", 300, 600),
            "fig3_3",
            ">",
            "fig3_3_lowvapour",
        ),
        Claim(
            "edges_first",
            "fig3_4 (no noise): the first steam forms nearer the walls than the centre "
            "(steam radius over the 20 steps after it appears above 0.383, the value for steam spread evenly)",
            "steam_radius",
            lambda ds: after_first_steam(ds, "steam_radius"),
            "fig3_4",
            ">",
            UNIFORM_RADIUS,
        ),
    ]


CLAIMS: dict[str, Callable[[], list[Claim]]] = {"table3_1": _table3_1}


# a study swept over these overrides is reported once per value, then claim by claim side by side
SPLIT_KEYS = ("scene.rho_reading",)
# the thesis's live particle count at 32^3 (section 3), for the droplet line of the report
THESIS_PARTICLES = (3000, 6000)


def _splits(ds: xr.Dataset) -> tuple[str | None, list]:
    """(coordinate name, values) of the first override of SPLIT_KEYS swept in ``ds`` (None, [None])."""
    for name, c in ds.coords.items():
        if c.attrs.get("override_key") in SPLIT_KEYS:
            vals = list(dict.fromkeys(str(v) for v in c.values))
            if len(vals) > 1:
                return name, vals
    return None, [None]


def _claim_table(rows: list[dict]) -> list[str]:
    lines = ["| claim | metric | left | | right | seeds holding | result |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['text']} | {r['metric']} | {r['left']} | {r['op']} | {r['right']} | "
            f"{r['share']:.0%} of {r['seeds']} | {'PASS' if r['pass'] else 'FAIL'} |"
        )
    return lines


def _particles_line(ds: xr.Dataset) -> list[str]:
    """fig3_1's live droplets over steps 300-600 against the thesis's count, when measured."""
    if "particle_count" not in ds or "fig3_1" not in set(map(str, ds["scene"].values)):
        return []
    vals = _by_scene(ds, window_mean(ds, "particle_count", 300, 600), "fig3_1").values()
    lo, hi = THESIS_PARTICLES
    return [f"- fig3_1 live droplets over steps 300-600: {_fmt(vals)} (thesis, 32^3: {lo:,}-{hi:,})"]


def report(name: str, ds: xr.Dataset) -> str:
    """The study's report as markdown: a row per claim with the measured values and pass/fail; a
    sweep over ``scene.rho_reading`` gets a table per reading and a summary of which reproduces each claim."""
    n_seeds = len(np.unique(ds["seed"].values)) if "seed" in ds.coords else 1
    lines = [
        f"# Study {name}: measured claims",
        "",
        f"{int(ds.sizes.get('run', 0))} runs, {n_seeds} seed(s) per scene. Values: mean ± std [min, max] "
        f"over the seeds. Pass: the claim holds for the seed means and in at least {SEED_SHARE:.0%} of "
        "the seeds.",
        "",
    ]
    split, values = _splits(ds)
    if split is None:
        particles = _particles_line(ds)
        lines += particles + ([""] if particles else []) + _claim_table(evaluate(ds, CLAIMS[name]()))
        return "\n".join(lines) + "\n"
    key = ds[split].attrs["override_key"]
    results = {}
    for v in values:
        sub = ds.isel(run=np.flatnonzero(ds[split].values.astype(str) == v))
        results[v] = evaluate(sub, CLAIMS[name]())
        particles = _particles_line(sub)
        lines += [f"## {key}={v}", ""] + particles + ([""] if particles else []) + _claim_table(results[v]) + [""]
    lines += [
        f"## Which {key} reproduces each claim",
        "",
        "| claim | " + " | ".join(values) + " | reproduced by |",
        "|---|" + "---|" * (len(values) + 1),
    ]
    for i, r in enumerate(results[values[0]]):
        passed = [v for v in values if results[v][i]["pass"]]
        cells = " | ".join("PASS" if results[v][i]["pass"] else "FAIL" for v in values)
        lines.append(f"| {r['text']} | {cells} | {', '.join(passed) if passed else 'none'} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# speed_vs_error: every swept choice's error against a 2x finer reference, and its time per step
#
# The reference is one more job of the sweep, ``<sweep dir>/reference``, run by the Hydra
# callback :class:`ReferenceRun` (hydra.callbacks in experiments/speed_vs_error.yaml) before the
# sweep's jobs start: the same command line without its sweeps, refined by ``refine`` (r) and
# with the reference's own choices (pressure=fft, exact to round-off; a second-order advection).
# It is derived from the sweep's config, so ``grid.shape=[8,8,8] run.steps=5`` on the command
# line gives a reference of 16 x 16 x 15 cells and 10 steps.  What r changes:
#
# - grid: h / r, the same air above the water.  The surface layer (the emitter's fixed values)
#   is one cell thick on any grid, so the reference's domain starts (r - 1) / r of a coarse
#   cell higher: its surface layer is the top 1/r of the coarse one, the water surface (the
#   top of the layer, z = h) and the domain's top are where they are on the coarse grid, and
#   the shape is [r nx, r ny, r nz - (r - 1)].  Without this the hot layer is r times thinner
#   and drives a weaker plume: the coarse jobs then differ from the reference by several times
#   the reference's own change, whatever their schemes;
# - time: run.dt / r for run.steps x r steps (the same end time), fields_every x r;
# - parameters given per cell: scene.epsilon x r (vorticity confinement is epsilon h (N x
#   omega), so epsilon h stays), scene.particle_mass / r^3 (as many droplets per cell, so
#   condensation comes in the same quanta of density) and scene.max_particles x r^3.
#
# ``steamlab-collect`` then compares each job's last snapshot of temperature and vapour in
# fields.nc with the reference's, averaged r:1 onto the coarse air cells
# (speed_vs_error_collect).

SPEED_VS_ERROR_FIELDS = ("temperature", "vapor")
REFERENCE_JOB = "reference"
REFERENCE_CHECK_JOB = "reference_check"


def _strip_overrides(overrides: list[str], drop_keys: set[str], drop_groups: set[str]) -> list[str]:
    """The non-sweep overrides of ``overrides`` minus those setting ``drop_keys`` or inside ``drop_groups``."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    kept = []
    for text in overrides:
        o = parser.parse_override(str(text))
        if o.is_sweep_override():
            continue
        key = o.key_or_group
        if key in drop_keys or key in drop_groups or key.split(".", 1)[0] in drop_groups:
            continue
        kept.append(str(text))
    return kept


def reference_overrides(config, refine: int = 2, choices: list[str] | tuple = ()) -> list[str]:
    """The command line of the reference run of a speed_vs_error sweep (see the block comment above)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if int(refine) != refine or refine < 1:
        raise ValueError(f"speed_vs_error: refine must be an integer >= 1, got {refine!r}")
    r = int(refine)
    parser = OverridesParser.create()
    groups = {parser.parse_override(str(c)).key_or_group for c in choices}
    nx, ny, nz = (int(s) for s in config.grid.shape)
    sc = config.scene
    derived = {
        "grid.shape": f"[{r * nx},{r * ny},{r * nz - (r - 1)}]",
        "grid.h": repr(float(config.grid.h) / r),
        "run.dt": repr(float(config.run.dt) / r),
        "run.steps": str(int(config.run.steps) * r),
        "output.fields_every": str(int(config.output.fields_every) * r),
        "scene.epsilon": repr(float(sc.epsilon) * r),
        "scene.particle_mass": repr(float(sc.particle_mass) / r**3),
        "scene.max_particles": str(int(sc.max_particles) * r**3),
        "run.progress": "false",
    }
    task = list(config.hydra.overrides.task)
    kept = _strip_overrides(task, set(derived) | groups, {g for g in groups if "." not in g})
    return kept + [f"{k}={v}" for k, v in derived.items()] + [str(c) for c in choices]


try:
    from hydra.experimental.callback import Callback as _Callback
except ImportError:  # pragma: no cover
    _Callback = object


class ReferenceRun(_Callback):
    """Hydra callback: runs a sweep's reference job into ``<sweep dir>/reference`` before its jobs.

    ``refine``: the refinement factor of grid and time step; ``choices``: the reference's own
    overrides (e.g. ``pressure=fft``).  ``check``: the overrides of a second reference on the
    same fine grid (``<sweep dir>/reference_check``, e.g. another second-order advection), whose
    difference from the first is how far the reference itself can be trusted; none when empty.
    Each run is ``python -m steamlab.cli.run`` with :func:`reference_overrides` and
    ``hydra.run.dir`` set, in the sweep's working directory, its output in
    ``<job>/reference.log``.  A failed reference is logged and recorded in its result.json;
    the sweep's jobs run all the same.
    """

    def __init__(self, refine: int = 2, choices=(), check=()) -> None:
        self.refine = int(refine)
        self.choices = [str(c) for c in (choices or ())]
        self.check = [str(c) for c in (check or ())]

    def on_multirun_start(self, config, **kwargs) -> None:
        from pathlib import Path

        sweep_dir = Path(str(config.hydra.sweep.dir)).resolve()
        self._run(config, sweep_dir / REFERENCE_JOB, self.choices)
        if self.check:
            self._run(config, sweep_dir / REFERENCE_CHECK_JOB, self.check)

    def _run(self, config, out, choices) -> None:
        import logging
        import os
        import subprocess
        import sys

        log = logging.getLogger("steamlab")
        out.mkdir(parents=True, exist_ok=True)
        args = reference_overrides(config, self.refine, choices) + [f"hydra.run.dir={out}"]
        log.info("speed_vs_error: %s run into %s: steamlab %s", out.name, out, " ".join(args))
        with open(out / "reference.log", "w") as f:
            f.write("steamlab " + " ".join(args) + "\n")
            f.flush()
            r = subprocess.run(
                [sys.executable, "-m", "steamlab.cli.run", *args],
                stdout=f,
                stderr=subprocess.STDOUT,
                cwd=os.getcwd(),
                env=dict(os.environ),
            )
        if r.returncode != 0:
            log.warning(
                "speed_vs_error: the %s run failed (exit %d); see %s", out.name, r.returncode, out / "reference.log"
            )


def _last_snapshot(path, names=SPEED_VS_ERROR_FIELDS):
    """({name: (z, y, x) array at the last snapshot}, {name: ... at the first}, time, (x_c, z_c)) of a fields.nc."""
    with xr.open_dataset(path, decode_timedelta=False) as f:
        last = {n: f[n].isel(time=-1).values.astype(float) for n in names}
        first = {n: f[n].isel(time=0).values.astype(float) for n in names}
        t = float(np.asarray(f["time"].values[-1], dtype=float))
        xz = (f["x_c"].values.astype(float), f["z_c"].values.astype(float))
    return last, first, t, xz


def coarsen(a: np.ndarray, r: int) -> np.ndarray:
    """Means over r x r x r blocks of a (z, y, x) array whose sides are multiples of r."""
    nz, ny, nx = a.shape
    if nz % r or ny % r or nx % r:
        raise ValueError(f"cannot coarsen shape {a.shape} by {r}")
    return a.reshape(nz // r, r, ny // r, r, nx // r, r).mean(axis=(1, 3, 5))


def reference_ratio(shape, ref_shape) -> int | None:
    """r when ``ref_shape`` is the aligned reference grid of ``shape`` ([r nx, r ny, r nz - (r - 1)]), else None."""
    nz, ny, nx = shape
    if not nx or ref_shape[2] % nx:
        return None
    r = ref_shape[2] // nx
    return r if r >= 1 and tuple(ref_shape) == (r * nz - (r - 1), r * ny, r * nx) else None


def air_average(ref: np.ndarray, r: int) -> np.ndarray:
    """The aligned reference's air cells averaged r:1 onto the coarse air cells (coarse layers 1 ..)."""
    return coarsen(ref[1:], r)


def field_errors(job_fields: dict, ref_fields: dict, ref_initial: dict) -> dict:
    """Relative RMS error per field over the coarse air cells: rms(q - R q_ref) / rms(R q_ref - R q_ref(t=0)).

    R averages the aligned reference (its layer 0 is the top 1/r of the coarse surface layer,
    its layers r (k - 1) + 1 .. r k make coarse layer k) onto the coarse air cells; the coarse
    surface layer, fixed by the emitter, is left out; the normaliser is how much the
    reference changed the field since the start.
    """
    out = {}
    for name, q in job_fields.items():
        r = reference_ratio(q.shape, ref_fields[name].shape)
        if r is None:
            raise ValueError(
                f"{name}: the reference's grid {ref_fields[name].shape} is not the aligned refinement of {q.shape}"
            )
        ref, ref0 = air_average(ref_fields[name], r), air_average(ref_initial[name], r)  # r = 1: the same grid
        d = q[1:] - ref
        scale = np.sqrt(np.mean((ref - ref0) ** 2))
        out[name] = float(np.sqrt(np.mean(d**2)) / scale) if scale > 0 else math.nan
    return out


def speed_vs_error_collect(table, ds, jobs, sweep_dir):
    """steamlab-collect's hook for the speed_vs_error study: error columns, the Pareto front, report.md.

    Adds to ``summary.csv`` (and along ``run`` to ``sweep.nc``): ``role`` (``reference``,
    ``reference check`` (its errors are its difference from the reference, on the same
    grid), ``compared``, or why a job is not compared), ``error_temperature``, ``error_vapor``
    (field_errors of the last snapshot), ``error`` (their mean), ``seconds_per_step`` (the
    job's median seconds_step), ``pareto`` (not dominated in (seconds_per_step, error)
    among the compared jobs) and ``default`` (the job whose swept choices are steamlab's
    defaults).  Returns (table, ds, report markdown).
    """
    import pandas as pd

    from steamlab.studies.speed_vs_error import pareto_front

    table = table.copy()
    by_name = {j.name: j for j in jobs}
    n = len(table)
    role = [""] * n
    errs = {name: [math.nan] * n for name in SPEED_VS_ERROR_FIELDS}
    ref_job = by_name.get(REFERENCE_JOB)
    ref = None
    if ref_job is None or ref_job.status != "completed" or not (ref_job.path / "fields.nc").exists():
        why = "no reference job" if ref_job is None else f"reference {ref_job.status}: {ref_job.error}"
    else:
        ref = _last_snapshot(ref_job.path / "fields.nc")
        why = ""
    for i, name in enumerate(table["job"]):
        j = by_name[name]
        if name == REFERENCE_JOB:
            role[i] = "reference"
            continue
        if ref is None:
            role[i] = f"not compared: {why}"
            continue
        if j.status != "completed" or not (j.path / "fields.nc").exists():
            role[i] = f"not compared: {j.status}"
            continue
        last, _, t, (x, z) = _last_snapshot(j.path / "fields.nc")
        r_last, r_first, r_t, (r_x, r_z) = ref
        shape, r_shape = last["temperature"].shape, r_last["temperature"].shape
        r = reference_ratio(shape, r_shape)
        if r is None:
            role[i] = f"not compared: the reference's grid {r_shape} is not the aligned refinement of {shape}"
            continue
        h, h_ref = x[0] * 2.0, r_x[0] * 2.0  # the cell sizes (x_c starts at h / 2)
        z_ref = r_z[1:].reshape(-1, r).mean(axis=1) + (h - h_ref)  # the reference's z in the job's frame
        if not (
            np.allclose(r_x.reshape(-1, r).mean(axis=1), x, rtol=1e-9, atol=1e-9)
            and np.allclose(z_ref, z[1:], rtol=1e-9, atol=1e-9)
        ):
            role[i] = "not compared: the grid does not cover the reference's domain (grid.h differs)"
            continue
        if not math.isclose(t, r_t, rel_tol=1e-9, abs_tol=1e-9):
            role[i] = f"not compared: last snapshot at t={t:g}, the reference's at t={r_t:g}"
            continue
        e = field_errors(last, r_last, r_first)
        for k, v in e.items():
            errs[k][i] = v
        role[i] = "reference check" if name == REFERENCE_CHECK_JOB else "compared"
    table["role"] = role
    for k in SPEED_VS_ERROR_FIELDS:
        table[f"error_{k}"] = errs[k]
    table["error"] = table[[f"error_{k}" for k in SPEED_VS_ERROR_FIELDS]].mean(axis=1, skipna=False)
    secs = table["median_seconds_step"] if "median_seconds_step" in table else pd.Series([math.nan] * n)
    table["seconds_per_step"] = secs.astype(float)
    compared = (table["role"] == "compared").values
    front = np.zeros(n, dtype=bool)
    front[compared] = pareto_front(table["seconds_per_step"].values[compared], table["error"].values[compared])
    table["pareto"] = front
    axes = _varying(table)
    defaults = _default_choices(axes)
    table["default"] = [
        bool(axes) and all(a in defaults and str(r[a]) == defaults[a] for a in axes) and r["role"] == "compared"
        for _, r in table.iterrows()
    ]
    if ds.sizes.get("run", 0):
        idx = table.set_index("job")
        runs = [str(r) for r in ds["run"].values]
        for col in ("role", "error_temperature", "error_vapor", "error", "seconds_per_step", "pareto", "default"):
            vals = [idx.loc[r, col] if r in idx.index else (math.nan if col != "role" else "") for r in runs]
            if col in ("pareto", "default"):
                vals = np.array(vals, dtype="int8")
            ds = ds.assign_coords({col: ("run", vals)}) if col == "role" else ds.assign({col: ("run", vals)})
        ds["error"].attrs = {
            "long_name": "mean relative RMS error of temperature and vapor against the reference",
            "units": "1",
        }
        ds["pareto"].attrs = {"long_name": "1 if not dominated in (seconds_per_step, error) among compared jobs"}
        ds["seconds_per_step"].attrs = {"long_name": "median seconds per step of the job", "units": "s"}
        ds["default"].attrs = {"long_name": "1 for the job whose swept choices are steamlab's defaults"}
    return table, ds, speed_vs_error_report(table, ref_job, why, sweep_dir)


def _varying(table) -> list[str]:
    """The override columns (between ``job`` and ``status`` in summary.csv) that vary among the compared jobs."""
    cols = list(table.columns)
    keys = cols[1 : cols.index("status")] if "status" in cols else []
    comp = table[table["role"] == "compared"]
    return [c for c in keys if c != "experiment" and comp[c].astype(str).nunique() > 1]


def _default_choices(keys) -> dict:
    """steamlab's default choice for each of ``keys`` that is a config group (e.g. advection -> semi_lagrangian)."""
    try:
        from steamlab.api import compose

        cfg = compose([])
    except Exception:  # pragma: no cover - the report is written without the default marked
        return {}
    out = {}
    for k in keys:
        node = cfg.get(k) if "." not in k else None
        if node is not None and hasattr(node, "get") and node.get("name") is not None:
            out[k] = str(node.name)
    return out


def speed_vs_error_report(table, ref_job, why: str, sweep_dir) -> str:
    """report.md of the speed_vs_error study: the compared jobs by time per step, the Pareto front marked."""
    import re
    from pathlib import Path

    lines = ["# Study speed_vs_error: error against time per step", ""]
    if ref_job is not None and (ref_job.path / "reference.log").exists():
        cmd = re.sub(r"\s*hydra\.run\.dir=\S+", "", (ref_job.path / "reference.log").read_text().splitlines()[0])
        lines += [f"Reference (job `{REFERENCE_JOB}`): `{cmd}`", ""]
    if why:
        lines += [f"**No errors: {why}.**", ""]
    check = table[table["role"] == "reference check"]
    if len(check):
        r = check.iloc[0]
        path = Path(sweep_dir) / str(r["job"]) / "reference.log"
        cmd = re.sub(r"\s*hydra\.run\.dir=\S+", "", path.read_text().splitlines()[0]) if path.exists() else ""
        lines += [
            f"Reference check (job `{r['job']}`{': `' + cmd + '`' if cmd else ''}) differs from the reference "
            f"by error T {r['error_temperature']:.3g}, error q_v {r['error_vapor']:.3g} (mean "
            f"{r['error']:.3g}): the reference is known to about that, so compared jobs whose errors "
            "differ by less are not ranked by this study.",
            "",
        ]
    axes = _varying(table)
    defaults = _default_choices(axes)
    comp = table[table["role"] == "compared"].sort_values("seconds_per_step")
    lines += [
        "Error: relative RMS difference of the last snapshot of each field from the reference averaged "
        "onto the job's air cells (blocks of r x r x r fine cells; the surface layer left out), divided by "
        "the RMS change of the reference since the start; `error` is the mean of the two. "
        "Time: the job's median seconds per "
        "step (result.json). Pareto: no other compared job is at least as fast and as accurate, and better "
        "in one.",
        "",
        "| " + " | ".join(axes + ["ms per step", "error T", "error q_v", "error", "Pareto", "default"]) + " |",
        "|" + "---|" * (len(axes) + 6),
    ]
    default_row = None
    for _, r in comp.iterrows():
        is_default = bool(r["default"])
        if is_default:
            default_row = r
        lines.append(
            "| "
            + " | ".join(
                [str(r[a]) for a in axes]
                + [
                    f"{1e3 * r['seconds_per_step']:.3g}",
                    f"{r['error_temperature']:.3g}",
                    f"{r['error_vapor']:.3g}",
                    f"{r['error']:.3g}",
                    "*" if r["pareto"] else "",
                    "default" if is_default else "",
                ]
            )
            + " |"
        )
    lines.append("")
    if default_row is not None:
        where = "on" if default_row["pareto"] else "NOT on"
        lines.append(
            "The default choices (" + ", ".join(f"{a}={defaults[a]}" for a in axes) + f") are {where} the Pareto front."
        )
    elif defaults:
        lines.append(
            "The default choices ("
            + ", ".join(f"{a}={v}" for a, v in defaults.items())
            + ") are not among the compared jobs."
        )
    others = table[~table["role"].isin(["compared", "reference", "reference check"])]
    for _, r in others.iterrows():
        lines.append(f"- job {r['job']}: {r['role']}")
    return "\n".join(lines) + "\n"


from steamlab.studies.stability import stability_collect  # noqa: E402  (its own module: a different study)
from steamlab.studies.steam_fog import steam_fog_collect  # noqa: E402  (its own module: a different study)
from steamlab.studies.validation import validation_collect  # noqa: E402  (its own module: a different study)

STUDY_COLLECTORS = {
    "speed_vs_error": speed_vs_error_collect,
    "stability": stability_collect,
    "steam_fog": steam_fog_collect,
    "validation": validation_collect,
}
