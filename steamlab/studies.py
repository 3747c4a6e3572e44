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

from dataclasses import dataclass
from typing import Callable

import numpy as np
import xarray as xr

ONSET_THRESHOLD = 0.05
ONSET_HOLD = 20
SEED_SHARE = 0.8
UNIFORM_RADIUS = (np.sqrt(2.0) + np.arcsinh(1.0)) / 6.0


def onset_step(index: np.ndarray, steps: np.ndarray, threshold: float = ONSET_THRESHOLD,
               hold: int = ONSET_HOLD) -> float:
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
    da.attrs = {"long_name": f"convection onset step: circulation_index > {ONSET_THRESHOLD} for "
                             f"{ONSET_HOLD + 1} consecutive steps", "units": "1"}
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
        out.append(float(np.nanmean(d[var].values[has[0]:has[0] + n])) if has.size else np.nan)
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
        rows.append({"claim": c.key, "text": c.text, "metric": c.metric, "left": f"{c.left}: {_fmt(lv.values())}",
                     "op": c.op, "right": (f"{c.right}: {_fmt(rv.values())}" if isinstance(c.right, str)
                                           else f"{c.right:.4g}"),
                     "seeds": len(held), "share": share, "pass": ok})
    return rows


def _table3_1() -> list[Claim]:
    late = lambda v, lo, hi: (lambda ds: window_mean(ds, v, lo, hi))  # noqa: E731
    return [
        Claim("roll_develops", "fig3_1: a domain-filling convection roll develops after about 300 steps "
              "(circulation index over steps 300-600 above its value over 100-250)",
              "circulation_index", late("circulation_index", 300, 600), "fig3_1", ">", "fig3_1",
              late("circulation_index", 100, 250)),
        Claim("lopsided", "fig3_1: the plume turns lopsided after about 300 steps (plume asymmetry over "
              "300-600 above its value over 100-250)",
              "plume_asymmetry", late("plume_asymmetry", 300, 600), "fig3_1", ">", "fig3_1",
              late("plume_asymmetry", 100, 250)),
        Claim("rho5_symmetric", "fig3_2 (rho = 5) stays more symmetric than fig3_1 past step 500",
              "plume_asymmetry", late("plume_asymmetry", 500, 600), "fig3_2", "<", "fig3_1"),
        Claim("rho5_more_steam", "fig3_2 (rho = 5) makes more steam rise than fig3_1",
              "steam_mass", late("steam_mass", 300, 600), "fig3_2", ">", "fig3_1"),
        Claim("vapour_more_steam", "fig3_3 makes more steam than fig3_1 (Table 3.1 also changes T_a: confounded)",
              "steam_mass", late("steam_mass", 300, 600), "fig3_3", ">", "fig3_1"),
        Claim("vapour_more_steam_fair", "fig3_3 makes more steam than fig3_3 with bottom vapour 0.5 + 1.0 noise "
              "(fig3_3_lowvapour: only the bottom vapour differs)",
              "steam_mass", late("steam_mass", 300, 600), "fig3_3", ">", "fig3_3_lowvapour"),
        Claim("edges_first", "fig3_4 (no noise): the first steam forms nearer the walls than the centre "
              "(steam radius over the 20 steps after it appears above 0.383, the value for steam spread evenly)",
              "steam_radius", lambda ds: after_first_steam(ds, "steam_radius"), "fig3_4", ">", UNIFORM_RADIUS),
    ]


CLAIMS: dict[str, Callable[[], list[Claim]]] = {"table3_1": _table3_1}


def report(name: str, ds: xr.Dataset) -> str:
    """The study's report as markdown: a row per claim with the measured values and pass/fail."""
    rows = evaluate(ds, CLAIMS[name]())
    n_seeds = len(np.unique(ds["seed"].values)) if "seed" in ds.coords else 1
    lines = [f"# Study {name}: measured claims", "",
             f"{int(ds.sizes.get('run', 0))} runs, {n_seeds} seed(s) per scene. Values: mean ± std [min, max] "
             f"over the seeds. Pass: the claim holds for the seed means and in at least {SEED_SHARE:.0%} of "
             "the seeds.", "",
             "| claim | metric | left | | right | seeds holding | result |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['text']} | {r['metric']} | {r['left']} | {r['op']} | {r['right']} | "
                     f"{r['share']:.0%} of {r['seeds']} | {'PASS' if r['pass'] else 'FAIL'} |")
    return "\n".join(lines) + "\n"
