"""The steam-fog study (``experiments/steam_fog.yaml``): steamlab's onset of steam against the
mixing-line criterion (Saunders 1964, "Sea smoke and steam fog"; docs/studies.md#steam-fog).

Saturated air over water at T_w mixes with room air at T_r and relative humidity RH.  Steam can
form only where the straight mixing line from (T_w, q_s(T_w)) to (T_r, RH q_s(T_r)) crosses the
saturation curve, i.e. only when T_w - T_r exceeds the onset difference dT*
(:func:`steamlab.physics.saturation.mixing_line_onset`, with the run's own saturation law).

Per run (from its ``diagnostics.nc`` and its resolved config):

- ``dT`` = T_bottom - T_a and ``rh`` = qv_ambient / q_s(T_a), the room's relative humidity;
- the window: the steps after the first third of the run (the transient: the plume has not yet
  filled the box), split into two halves;
- ``condensed_fraction``: the water condensed into droplets over the window (``condensed_mass``)
  over the vapour the water gave over the same steps (``water_emitted``), and the same for each
  half;
- ``steam``: steam forms when the fraction is at least ``STEAM_FRACTION`` (1e-5) in *each* half,
  so that a burst of a few parcels is not steam and the steam must persist.  Below dT* no state
  on the mixing line is supersaturated, so a model that mixes on the line condenses exactly
  nothing; the threshold has to keep single stochastic parcels and any slight departure from the
  line (a limited scheme, unequal diffusivities) from counting, and be small enough that the
  colder room the fraction needs to reach it once the line is supersaturated (it grows about as
  the cube of dT - dT*: the line's largest excess as the square, its supersaturated stretch
  linearly) stays well inside 2 K.  The report also gives the result at ten times the threshold.

Per (T_w, RH), the runs sorted by dT:

- the onset bracket: ``dT_dry``, the largest dT without steam, and ``dT_steam``, the smallest with;
  ``monotone`` when every run without steam has a smaller dT than every run with steam;
- ``dT_onset``: the bracket's midpoint (half the room spacing is its uncertainty);
- ``dT_no_condensation`` and ``dT_condensation``: the same bracket without a threshold, for any
  condensation at all over the window (a fraction > 0);
- pass: monotone, both ends of the bracket found, and the whole bracket within ``PASS_K`` (2 K) of
  dT*: dT* - 2 <= dT_dry and dT_steam <= dT* + 2.

``steamlab-collect`` writes the per-(T_w, RH) table to ``steam_fog_onsets.csv`` and report.md;
summary.csv and sweep.nc get the per-run values (``RUN_COLUMNS``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

STEAM_FRACTION = 1e-5  # condensed / emitted, in each half of the window
SENSITIVITY = 10.0  # the report also counts the passes at this many times STEAM_FRACTION
TRANSIENT_SHARE = 1.0 / 3.0  # the first third of the run is left out
PASS_K = 2.0  # K: the largest |onset - dT*| that passes
ONSETS_CSV = "steam_fog_onsets.csv"  # the per-(T_w, RH) table, beside summary.csv

RUN_COLUMNS = (
    "T_w",
    "rh",
    "T_r",
    "dT",
    "dT_predicted",
    "condensed_fraction",
    "condensed_fraction_first",
    "condensed_fraction_second",
    "condensed_parcels",
    "steam",
)


def window_fractions(condensed, emitted, transient_share: float = TRANSIENT_SHARE) -> tuple[float, float, float]:
    """(whole window, first half, second half) of the condensed fraction of one run.

    ``condensed``: the water condensed each step; ``emitted``: the cumulative water the surface
    gave after each step (both along the steps, NaN past the last completed step).  The window is
    the steps after the first ``transient_share`` of the completed ones.  A half whose emitted
    water is not positive gives NaN.
    """
    c = np.asarray(condensed, dtype=float)
    e = np.asarray(emitted, dtype=float)
    done = np.flatnonzero(np.isfinite(c) & np.isfinite(e))
    n = int(done.max() + 1) if done.size else 0
    start = int(math.ceil(transient_share * n))
    if n - start < 2:
        return math.nan, math.nan, math.nan
    mid = start + (n - start) // 2

    def frac(a, b):  # steps a..b-1 (0-based); emitted over them is e[b-1] - e[a-1]
        given = e[b - 1] - (e[a - 1] if a > 0 else 0.0)
        return float(np.sum(c[a:b]) / given) if given > 0 else math.nan

    return frac(start, n), frac(start, mid), frac(mid, n)


def steam_forms(first: float, second: float, threshold: float = STEAM_FRACTION) -> bool:
    """Steam forms when the condensed fraction reaches ``threshold`` in both halves of the window."""
    return bool(np.isfinite(first) and np.isfinite(second) and first >= threshold and second >= threshold)


def onset_bracket(dT, steam) -> dict:
    """The onset of one (T_w, RH) from its runs: ``dT_dry`` (the largest dT without steam, NaN if
    none), ``dT_steam`` (the smallest with steam, NaN if none), ``monotone`` (every dry run below
    every steaming one) and ``dT_onset`` (the bracket's midpoint, NaN unless both ends exist)."""
    dT = np.asarray(dT, dtype=float)
    steam = np.asarray(steam, dtype=bool)
    dry_dT, wet_dT = dT[~steam], dT[steam]
    lo = float(dry_dT.max()) if dry_dT.size else math.nan
    hi = float(wet_dT.min()) if wet_dT.size else math.nan
    monotone = not (dry_dT.size and wet_dT.size) or bool(dry_dT.max() < wet_dT.min())
    mid = 0.5 * (lo + hi) if np.isfinite(lo) and np.isfinite(hi) else math.nan
    return {"dT_dry": lo, "dT_steam": hi, "monotone": monotone, "dT_onset": mid}


def passes(predicted: float, bracket: dict, tol: float = PASS_K) -> bool:
    """The whole bracket within ``tol`` of the prediction, and the runs monotone."""
    lo, hi = bracket["dT_dry"], bracket["dT_steam"]
    return bool(
        bracket["monotone"] and np.isfinite(lo) and np.isfinite(hi) and predicted - tol <= lo and hi <= predicted + tol
    )


def _resolved_config(job) -> dict | None:
    """The run's resolved config: the provenance ``config_yaml`` of its diagnostics.nc."""
    import yaml

    path = Path(job.path) / "diagnostics.nc"
    if not path.exists():
        return None
    try:
        with xr.open_dataset(path) as d:
            text = d.attrs.get("config_yaml", "")
    except Exception:  # an unreadable file: the job is reported without a value
        return None
    return yaml.safe_load(text) or {}


def _run_row(job, ds: xr.Dataset) -> dict:
    from steamlab.physics.saturation import law_code, mixing_line_onset, saturation_density_np

    row = {k: math.nan for k in RUN_COLUMNS}
    row["steam"] = False
    cfg = _resolved_config(job)
    if not cfg or job.name not in ds["run"].values:
        return row
    sc = cfg["scene"]
    law = law_code(sc.get("saturation", "thesis"))
    consts = (float(sc.get("S_a", 0.0)), float(sc.get("S_b", 0.0)), float(sc.get("S_s", 0.0)))
    T_w, T_r = float(sc["T_bottom"]), float(sc["T_a"])
    qs_r = float(saturation_density_np(T_r, *consts, law))
    rh = float(sc["qv_ambient"]) / qs_r if qs_r > 0 else math.nan
    d = ds.sel(run=job.name)
    whole, first, second = window_fractions(d["condensed_mass"].values, d["water_emitted"].values)
    try:
        pred = mixing_line_onset(T_w, float(sc["qv_bottom"]), min(max(rh, 0.0), 1.0), *consts, law=law)
    except ValueError:
        pred = math.nan
    c = d["condensed_mass"].values
    n = int(np.isfinite(c).sum())
    start = int(math.ceil(TRANSIENT_SHARE * n))
    row.update(
        {
            "T_w": T_w,
            "rh": round(rh, 6),
            "T_r": T_r,
            "dT": T_w - T_r,
            "dT_predicted": pred,
            "condensed_fraction": whole,
            "condensed_fraction_first": first,
            "condensed_fraction_second": second,
            "condensed_parcels": float(np.nansum(c[start:n]) / float(sc["particle_mass"])),
            "steam": steam_forms(first, second),
            "T_bottom_noise": float(sc.get("T_bottom_noise", 0.0)),
            "D_v_over_D_t": float(sc.get("D_0", 0.0)) * T_w / float(sc["D_t"]) if float(sc.get("D_t", 0)) else math.nan,
            "units": sc.get("units", "grid"),
            "steps": n,
        }
    )
    return row


def groups(runs: pd.DataFrame, threshold: float = STEAM_FRACTION) -> pd.DataFrame:
    """One row per (T_w, RH): the prediction, the onset bracket (steam at ``threshold``) and the
    condensation bracket, pass/fail."""
    out = []
    ok = runs[np.isfinite(runs["dT"])]
    for (T_w, rh), g in ok.groupby([ok["T_w"].round(6), ok["rh"].round(4)], sort=True):
        g = g.sort_values("dT")
        pred = float(np.nanmedian(g["dT_predicted"]))
        halves = zip(g["condensed_fraction_first"], g["condensed_fraction_second"])
        wet = [steam_forms(a, b, threshold) for a, b in halves]
        br = onset_bracket(g["dT"], wet)
        cond = onset_bracket(g["dT"], np.nan_to_num(g["condensed_fraction"].values) > 0)
        out.append(
            {
                "T_w": T_w,
                "rh": rh,
                "dT_predicted": pred,
                "rooms": len(g),
                **br,
                "dT_no_condensation": cond["dT_dry"],
                "dT_condensation": cond["dT_steam"],
                "spacing": float(np.median(np.diff(g["dT"].values))) if len(g) > 1 else math.nan,
                "pass": passes(pred, br),
                "D_v_over_D_t": float(g["D_v_over_D_t"].median()),
            }
        )
    return pd.DataFrame(out)


def _t(T, units) -> str:
    return f"{T - 273.15:.1f} C" if units == "SI" else f"{T:.4g}"


def _f(x, spec=".2f") -> str:
    if not np.isfinite(x):
        return "–"
    digits = int(spec.strip("+.f") or 0)
    return format(round(float(x), digits) + 0.0, spec)  # + 0.0: no "-0.00"


def report(runs: pd.DataFrame, table: pd.DataFrame, skipped: list[str], strict: pd.DataFrame | None = None) -> str:
    """report.md of the study: the onset per (T_w, RH) against the mixing line, then every run."""
    units = runs["units"].dropna().iloc[0] if "units" in runs and runs["units"].notna().any() else "grid"
    n_pass = int(table["pass"].sum()) if len(table) else 0
    lines = [
        "# Study steam_fog: the onset of steam against the mixing-line criterion",
        "",
        f"{len(runs)} runs. Steam forms when the water condensed over the last two thirds of a run is at least "
        f"{STEAM_FRACTION:g} of the vapour the water gave over the same steps, in each half of that window. "
        "dT = T_w - T_r; dT* is the mixing-line prediction with the runs' own saturation law "
        "(steamlab.physics.saturation.mixing_line_onset). The onset is bracketed by the largest dT without "
        "steam and the smallest with it; *pass*: the runs are monotone in dT and the whole bracket lies within "
        f"{PASS_K:g} K of dT*. The condensation columns bracket the same way any condensation at all "
        "(no threshold).",
        "",
        "| T_w | RH | dT* predicted (K) | rooms | no steam up to dT (K) | steam from dT (K) | onset (K) "
        "| onset - dT* (K) | no condensation up to / condensation from dT (K) | D_v / D_t | result |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        lines.append(
            f"| {_t(r['T_w'], units)} | {r['rh']:.0%} | {r['dT_predicted']:.2f} | {r['rooms']} | {_f(r['dT_dry'])} "
            f"| {_f(r['dT_steam'])} | {_f(r['dT_onset'])} ± {_f(r['spacing'] / 2, '.1f')} "
            f"| {_f(r['dT_onset'] - r['dT_predicted'], '+.2f')} "
            f"| {_f(r['dT_no_condensation'])} / {_f(r['dT_condensation'])} "
            f"| {r['D_v_over_D_t']:.2f} | {'PASS' if r['pass'] else '**FAIL**'}"
            f"{'' if r['monotone'] else ' (not monotone)'} |"
        )
    lines += ["", f"{n_pass} of {len(table)} (T_w, RH) pass.", ""]
    if strict is not None and len(strict):
        bad = [
            f"{_t(r['T_w'], units)} at {r['rh']:.0%} (steam from dT* {_f(r['dT_steam'] - r['dT_predicted'], '+.2f')} K)"
            for _, r in strict.iterrows()
            if not r["pass"]
        ]
        lines += [
            f"With a threshold {SENSITIVITY:g} times higher ({SENSITIVITY * STEAM_FRACTION:g}): "
            f"{int(strict['pass'].sum())} of {len(strict)} pass" + (f"; not {', '.join(bad)}." if bad else "."),
            "",
        ]
    if (runs.get("T_bottom_noise", pd.Series(dtype=float)).fillna(0) > 0).any():
        lines += [
            "Warning: some runs have scene.T_bottom_noise > 0, so their surface is not one state "
            "(T_w, q_s(T_w)); the prediction uses T_bottom and qv_bottom.",
            "",
        ]
    lines += [
        "Every run:",
        "",
        "| T_w | RH | T_r | dT (K) | dT - dT* (K) | condensed fraction | first half | second half "
        "| parcels condensed | steam |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in runs.sort_values(["T_w", "rh", "dT"]).iterrows():
        if not np.isfinite(r["dT"]):
            continue
        lines.append(
            f"| {_t(r['T_w'], units)} | {r['rh']:.0%} | {_t(r['T_r'], units)} | {r['dT']:.2f} "
            f"| {r['dT'] - r['dT_predicted']:+.2f} | {r['condensed_fraction']:.3g} "
            f"| {r['condensed_fraction_first']:.3g} | {r['condensed_fraction_second']:.3g} "
            f"| {r['condensed_parcels']:.0f} | {'yes' if r['steam'] else 'no'} |"
        )
    for s in skipped:
        lines.append(f"- job {s}")
    return "\n".join(lines) + "\n"


def steam_fog_collect(table: pd.DataFrame, ds: xr.Dataset, jobs, sweep_dir):
    """steamlab-collect's step for the study: columns per run, the per-(T_w, RH) table, report.md."""
    rows, skipped = [], []
    has = ds.sizes.get("run", 0) and "condensed_mass" in ds and "water_emitted" in ds
    for j in jobs:
        if j.status != "completed" or not has:
            skipped.append(f"{j.name}: {j.status} {j.error}".strip())
            rows.append({k: math.nan for k in RUN_COLUMNS} | {"steam": False})
            continue
        rows.append(_run_row(j, ds))
    runs = pd.DataFrame(rows, index=[j.name for j in jobs])
    for k in RUN_COLUMNS:
        table[k] = [runs.at[j, k] if j in runs.index else math.nan for j in table["job"]]
    if ds.sizes.get("run", 0):
        for k in RUN_COLUMNS:
            vals = [runs.at[r, k] if r in runs.index else math.nan for r in ds["run"].values]
            ds = ds.assign_coords({k: ("run", np.asarray(vals, dtype=float))})
    done = runs[runs.index.isin([j.name for j in jobs if j.status == "completed"])]
    tab = groups(done) if len(done) else pd.DataFrame()
    strict = groups(done, SENSITIVITY * STEAM_FRACTION) if len(done) else pd.DataFrame()
    if sweep_dir is not None:
        tab.to_csv(Path(sweep_dir) / ONSETS_CSV, index=False)
    return table, ds, report(done, tab, skipped, strict)
