"""The stability study (``experiments/stability.yaml``): steamlab-collect's table of hard cases.

Each job is one hard case (``conf/case/NAME.yaml``, its ``case`` block naming it and the
outcome it must have).  Per job, from its ``diagnostics.nc`` and ``result.json``:

- ``steps_run`` of ``steps_requested``;
- ``max_speed``: the largest cell-centre speed over the run, cells per unit time (grid units);
- ``max_cfl``: the largest face CFL, cells per step;
- ``speed_growth``: the largest speed of the run's second half over that of its first half
  (below about 1 for a flow that has stopped growing);
- ``budget_error``: the largest |water_budget_error| over the run (relative to W0 + emitted);
- ``droplets``: the droplet count at the last step;
- ``outcome``: ``bounded`` (completed, every diagnostic finite, the CFL within
  ``run.max_cfl``), ``refused`` (stopped before its first step, with the message),
  ``stopped`` (stopped by the guard or a plugin's bound after some steps), or the job's
  status (``crashed``, ``missing``, ``running``);
- ``passed``: the outcome is ``case.expect``, and a bounded case's budget error is below
  ``case.budget_tol`` (default 1e-8: round-off, or implicit diffusion's CG tolerance; null
  for a non-conservative advection scheme, whose mass error is reported, not checked).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr

COLUMNS = (
    "case",
    "description",
    "expect",
    "outcome",
    "passed",
    "steps_run",
    "max_speed",
    "max_cfl",
    "speed_growth",
    "budget_error",
    "droplets",
    "message",
)


def _config(job) -> dict:
    import yaml

    f = Path(job.path) / ".hydra" / "config.yaml"
    try:
        return yaml.safe_load(f.read_text()) or {}
    except (OSError, yaml.YAMLError):
        return {}


def _diagnostics(path: Path) -> dict:
    out = {
        "steps_run": 0,
        "max_speed": math.nan,
        "max_cfl": math.nan,
        "speed_growth": math.nan,
        "budget_error": math.nan,
        "droplets": math.nan,
        "finite": True,
    }
    if not path.exists():
        return out
    try:
        with xr.open_dataset(path) as ds:
            n = int(ds.sizes.get("time", 0))
            out["steps_run"] = n
            if n == 0:
                return out
            speed, cfl = ds["max_speed"].values, ds["cfl"].values
            budget, count = ds["water_budget_error"].values, ds["particle_count"].values
            out["finite"] = bool(
                all(
                    np.isfinite(ds[v].values).all()
                    for v in ("max_speed", "steam_mass", "vapor_mass", "kinetic_energy", "water_budget_error")
                )
            )
    except (OSError, ValueError, KeyError):
        return out
    out["max_speed"] = float(np.nanmax(speed))
    out["max_cfl"] = float(np.nanmax(cfl))
    half = len(speed) // 2
    if half and np.nanmax(speed[:half]) > 0:
        out["speed_growth"] = float(np.nanmax(speed[half:]) / np.nanmax(speed[:half]))
    out["budget_error"] = float(np.nanmax(np.abs(budget)))
    out["droplets"] = int(count[-1])
    return out


def case_row(job) -> dict:
    """One job's row of the stability table (the module docstring says what each column is)."""
    cfg = _config(job)
    case = cfg.get("case") or {}
    max_cfl = float((cfg.get("run") or {}).get("max_cfl") or 0.0)
    d = _diagnostics(Path(job.path) / "diagnostics.nc")
    if job.status == "completed" and d["finite"] and (not max_cfl or d["max_cfl"] <= max_cfl):
        outcome = "bounded"
    elif job.status == "failed":
        outcome = (
            "refused" if int(job.result.get("steps_completed", 0) or 0) == 0 and d["steps_run"] == 0 else "stopped"
        )
    elif job.status == "completed":
        outcome = "unbounded"
    else:
        outcome = job.status
    expect = case.get("expect")
    tol = case.get("budget_tol", 1e-8)
    passed = outcome == expect and (outcome != "bounded" or tol is None or d["budget_error"] < tol)
    return {
        "case": case.get("name") or job.name,
        "description": case.get("description", ""),
        "expect": expect,
        "outcome": outcome,
        "passed": bool(passed),
        "steps_run": d["steps_run"],
        "steps_requested": job.result.get("steps_requested", math.nan),
        "max_speed": d["max_speed"],
        "max_cfl": d["max_cfl"],
        "speed_growth": d["speed_growth"],
        "budget_error": d["budget_error"],
        "budget_tol": tol,
        "droplets": d["droplets"],
        "message": job.error if outcome != "bounded" else "",
    }


def _g(x, fmt) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def stability_report(rows: list[dict]) -> str:
    """report.md: the table of cases, then the verdict."""
    lines = [
        "# Stability study: the hard cases",
        "",
        "Max speed in cells per unit time; speed growth = the largest speed of the second half "
        "of the run over that of the first; budget error = the largest |water_budget_error|.",
        "",
        "| case | steps run | max speed | max CFL | speed growth | budget error | droplets | outcome | expected "
        "| passed |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        steps = f"{r['steps_run']} / {_g(r['steps_requested'], 'd') if isinstance(r['steps_requested'], int) else ''}"
        out = r["outcome"] + (f": {r['message']}" if r["message"] else "")
        lines.append(
            f"| {r['description'] or r['case']} (`+case={r['case']}`) | {steps} | {_g(r['max_speed'], '.3g')} "
            f"| {_g(r['max_cfl'], '.3g')} | {_g(r['speed_growth'], '.2f')} | {_g(r['budget_error'], '.1e')} "
            f"| {_g(r['droplets'], 'd')} "
            f"| {out} | {r['expect']} | {'yes' if r['passed'] else 'NO'} |"
        )
    failed = [r["case"] for r in rows if not r["passed"]]
    lines += [
        "",
        f"{len(rows) - len(failed)} of {len(rows)} cases have their expected outcome, a bounded one "
        "with its largest |water_budget_error| below its case.budget_tol"
        + ("." if not failed else f"; not: {', '.join(failed)}."),
    ]
    unchecked = [r["case"] for r in rows if r["outcome"] == "bounded" and r["budget_tol"] is None]
    if unchecked:
        lines.append(f"Budget reported, not checked (a non-conservative scheme): {', '.join(unchecked)}.")
    return "\n".join(lines) + "\n"


def stability_collect(table, ds, jobs, sweep_dir):
    """steamlab-collect's hook for the stability study: the columns above, and report.md."""
    table = table.copy()
    by_name = {j.name: j for j in jobs}
    rows = [case_row(by_name[name]) for name in table["job"]]
    for col in COLUMNS:
        if col in ("case", "description", "expect", "outcome", "message"):
            table[col] = [r[col] if r[col] is not None else "" for r in rows]
        else:
            table[col] = [r[col] for r in rows]
    if ds.sizes.get("run", 0):
        runs = [str(x) for x in ds["run"].values]
        by_run = dict(zip(table["job"], rows))
        for col in ("outcome", "passed", "max_cfl", "budget_error"):
            vals = [by_run[r][col] if r in by_run else None for r in runs]
            if col == "outcome":
                ds = ds.assign_coords({col: ("run", [v or "" for v in vals])})
            elif col == "passed":
                ds = ds.assign_coords({col: ("run", np.array([bool(v) for v in vals]))})
            else:
                ds = ds.assign_coords({col: ("run", np.array([math.nan if v is None else v for v in vals], float))})
    return table, ds, stability_report(rows)
