"""Collection of a Hydra multirun directory: ``steamlab-collect SWEEP_DIR``.

A job is a directory holding ``.hydra/overrides.yaml``.  Everything is read from the
files the jobs wrote (``result.json``, ``diagnostics.nc``), never from Hydra callbacks,
so failed, killed and still-running jobs are collected too.  Two files are written
into SWEEP_DIR:

- ``summary.csv``: a row per job: ``job``, one column per override key, ``status``
  (``completed``, ``failed``; ``crashed`` when there is no result.json but a
  diagnostics.nc, ``missing`` when there is neither), ``error``, ``steps_requested``,
  ``steps_completed``, any other scalar of result.json, the final metrics and the
  timings (a name already taken gets the prefix ``final_`` or ``timing_``).
- ``sweep.nc``: the diagnostics of every job that has a diagnostics.nc, along
  ``run`` (the job names) and ``step`` (the step number; a run's model time is the
  coordinate ``time(run, step)``, so runs of different ``run.dt`` line up by step and
  shorter runs are padded with NaN).  Every override is a coordinate along ``run``
  (``scene.rho`` becomes ``scene_rho``, the key kept in its ``override_key``
  attribute), and so is ``status``; ``error`` is a variable.  Provenance attributes
  shared by all runs stay global; those that differ (``config_yaml``, ``seed``, ...)
  become string or integer variables along ``run``.

A study (the ``study`` key its experiment file sets) may add a collection step:
``studies.STUDY_COLLECTORS[study](table, ds, jobs, sweep_dir)`` returns the table and
dataset with its columns added and the text of ``report.md`` (``speed_vs_error``: each
job's error against the sweep's reference job, its time per step and the Pareto front).
Studies with claims (``studies.CLAIMS``, e.g. ``table3_1``) get ``report.md`` from them.
A tuning sweep (``hydra/sweeper=optuna``, its ``optuna.yaml``) also gets ``tuning.json``,
``tuning.md`` and pictures (steamlab.studies.tuning).
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

log = logging.getLogger("steamlab")

SUMMARY = "summary.csv"
SWEEP_NC = "sweep.nc"
BASE_COLUMNS = ("job", "status", "error", "steps_requested", "steps_completed")


class CollectError(RuntimeError):
    """Nothing to collect: the directory does not exist or holds no job."""


@dataclass
class Job:
    """What one job directory holds."""

    name: str
    path: Path
    overrides: dict[str, tuple[object, str]] = field(default_factory=dict)  # key -> (value, text)
    result: dict = field(default_factory=dict)
    status: str = "missing"
    error: str = ""


def _natural(name: str) -> list:
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def find_jobs(sweep_dir: Path) -> list[Path]:
    """Job directories under ``sweep_dir`` (any depth, Hydra's ``.submitit`` folder excluded)."""
    found = []
    for f in sweep_dir.glob("**/.hydra/overrides.yaml"):
        job = f.parent.parent
        if ".submitit" not in job.relative_to(sweep_dir).parts:
            found.append(job)
    return sorted(set(found), key=lambda p: _natural(p.relative_to(sweep_dir).as_posix()))


def parse_overrides(lines: list[str]) -> dict[str, tuple[object, str]]:
    """``["scene.rho=5", "+experiment=x"]`` -> ``{"scene.rho": (5, "5"), "experiment": ("x", "x")}``."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    out: dict[str, tuple[object, str]] = {}
    parser = OverridesParser.create()
    for line in lines:
        line = str(line)
        try:
            o = parser.parse_override(line)
        except Exception:  # not Hydra syntax: keep the text after the first '='
            key, _, text = line.lstrip("+~").partition("=")
            out[key] = (text, text)
            continue
        key = o.key_or_group + (f"@{o.package}" if o.package else "")
        if o.is_delete():
            out[key] = ("~", "~")
            continue
        text = o.get_value_element_as_str()
        value = o.value()
        out[key] = (value if isinstance(value, (bool, int, float, str)) or value is None else text, text)
    return out


def read_job(sweep_dir: Path, path: Path) -> Job:
    import yaml

    name = path.relative_to(sweep_dir).as_posix()
    job = Job(name=path.name if name == "." else name, path=path)
    try:
        job.overrides = parse_overrides(yaml.safe_load((path / ".hydra" / "overrides.yaml").read_text()) or [])
    except (OSError, yaml.YAMLError) as exc:
        log.warning("%s: unreadable .hydra/overrides.yaml (%s)", path, exc)
    try:  # steps_requested of a job that failed before writing it
        steps = (yaml.safe_load((path / ".hydra" / "config.yaml").read_text()) or {}).get("run", {}).get("steps")
    except (OSError, yaml.YAMLError, AttributeError):
        steps = None
    res = path / "result.json"
    has_diag = (path / "diagnostics.nc").exists()
    if res.exists():
        try:
            job.result = json.loads(res.read_text())
            job.status = str(job.result.get("status", "unknown"))
            job.error = str(job.result.get("error") or "")
        except (OSError, ValueError) as exc:
            job.status, job.error = "crashed", f"unreadable result.json: {exc}"
    elif has_diag:
        job.status = "crashed"
        job.error = "no result.json: the job was killed or is still running"
    else:
        job.status, job.error = "missing", "no result.json and no diagnostics.nc: the job never ran or is queued"
    if isinstance(steps, int):
        job.result.setdefault("steps_requested", steps)
    return job


def _column(pairs: list[tuple[object, str] | None]) -> list:
    """One override's values across jobs, in one type: bool, int, float (NaN if absent) or str."""
    vals = [p[0] if p else None for p in pairs]
    present = [v for v in vals if v is not None]
    if present and len(present) == len(vals) and all(isinstance(v, bool) for v in vals):
        return vals
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        if len(present) == len(vals) and all(isinstance(v, int) for v in vals):
            return vals
        return [float(v) if v is not None else math.nan for v in vals]
    return [p[1] if p else "" for p in pairs]


def _override_keys(jobs: list[Job]) -> list[str]:
    keys: list[str] = []
    for j in jobs:
        keys += [k for k in j.overrides if k not in keys]
    return keys


def summary_frame(jobs: list[Job]) -> pd.DataFrame:
    """The summary table, one row per job."""
    keys = _override_keys(jobs)
    cols: dict[str, list] = {"job": [j.name for j in jobs]}
    for k in keys:
        cols[k] = _column([j.overrides.get(k) for j in jobs])
    cols["status"] = [j.status for j in jobs]
    cols["error"] = [j.error for j in jobs]
    cols["steps_requested"] = [j.result.get("steps_requested", math.nan) for j in jobs]
    cols["steps_completed"] = [j.result.get("steps_completed", math.nan) for j in jobs]
    extra: list[str] = []  # other scalars of result.json, e.g. "animation"
    for j in jobs:
        extra += [
            k
            for k, v in j.result.items()
            if k not in cols
            and k not in extra
            and k != "out_dir"
            and k not in ("final", "timings")
            and isinstance(v, (str, int, float))
        ]
    for k in extra:
        cols[k] = [j.result.get(k) for j in jobs]
    for section, prefix in (("final", "final_"), ("timings", "timing_")):
        names: list[str] = []
        for j in jobs:
            names += [n for n in (j.result.get(section) or {}) if n not in names]
        for n in names:
            col = n if n not in cols else prefix + n
            cols[col] = [(j.result.get(section) or {}).get(n, math.nan) for j in jobs]
    return pd.DataFrame(cols)


def _nc_name(key: str, taken) -> str:
    name = re.sub(r"[^A-Za-z0-9_]", "_", key)
    if not name or not (name[0].isalpha() or name[0] == "_"):
        name = "p_" + name
    while name in taken:
        name = "param_" + name
    return name


def _attr_value(v):
    """A netCDF-safe global attribute value (str, int or float)."""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    return str(v)


def _open_diagnostics(path: Path) -> xr.Dataset | None:
    try:
        with xr.open_dataset(path, decode_timedelta=False) as ds:
            ds = ds.load()
    except Exception as exc:  # e.g. a header cut short by a kill
        log.warning("%s: unreadable (%s); left out of %s", path, exc, SWEEP_NC)
        return None
    if "step" in ds and "time" in ds.dims:
        ds = ds.swap_dims(time="step").reset_coords("time")
    for v in ds.variables.values():
        v.encoding = {}
    return ds


def sweep_dataset(jobs: list[Job], sweep_dir: Path) -> xr.Dataset:
    """All jobs' diagnostics along ``run``; an empty Dataset when no job has a diagnostics.nc."""
    runs, dsets = [], []
    for j in jobs:
        if (j.path / "diagnostics.nc").exists():
            ds = _open_diagnostics(j.path / "diagnostics.nc")
            if ds is not None:
                runs.append(j)
                dsets.append(ds)
                if "steps_completed" not in j.result:
                    j.result["steps_completed"] = int(ds.sizes.get("step", 0))
    if not dsets:
        return xr.Dataset()
    ids = [j.name for j in runs]
    attrs = [dict(d.attrs) for d in dsets]
    out = xr.concat(
        dsets,
        dim=pd.Index(ids, name="run"),
        data_vars="all",
        coords="minimal",
        join="outer",
        compat="override",
        combine_attrs="override",
        fill_value=np.nan,
    )
    if "time" in out.data_vars:
        out = out.set_coords("time")
    taken = set(out.variables) | set(out.dims)
    for key in _override_keys(runs):
        name = _nc_name(key, taken)
        taken.add(name)
        out = out.assign_coords({name: ("run", _column([j.overrides.get(key) for j in runs]))})
        out[name].attrs = {"long_name": f"override {key}", "override_key": key}
    out = out.assign_coords(status=("run", [j.status for j in runs]))
    out["status"].attrs = {"long_name": "job status (completed, failed, crashed)"}
    out["error"] = ("run", [j.error for j in runs])
    out["error"].attrs = {"long_name": "error message of a failed job (empty if none)"}
    out["run"].attrs = {"long_name": "job (sub-directory of the sweep directory)"}
    out.attrs, out.encoding = {}, {}
    for key in sorted({k for a in attrs for k in a}):
        vals = [_attr_value(a[key]) if key in a else "" for a in attrs]
        if all(v == vals[0] for v in vals):
            out.attrs[key] = vals[0]
        else:
            name = _nc_name(key, taken) if key not in taken else _nc_name("attr_" + key, taken)
            taken.add(name)
            kinds = {type(v) for v in vals}
            out[name] = ("run", vals if len(kinds) == 1 else [str(v) for v in vals])
            out[name].attrs = {"long_name": f"the run's global attribute {key}"}
    out.attrs.update(
        {
            "source": "steamlab-collect",
            "sweep_dir": str(sweep_dir.resolve()),
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "n_jobs": len(jobs),
            "n_runs": len(runs),
        }
    )
    return out


def _write_atomic(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def collect(sweep_dir) -> tuple[pd.DataFrame, xr.Dataset]:
    """Write ``summary.csv`` and ``sweep.nc`` into ``sweep_dir``; return them (table, dataset)."""
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")  # jobs may still be writing
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise CollectError(f"{sweep_dir} is not a directory")
    paths = find_jobs(sweep_dir)
    if not paths:
        raise CollectError(f"{sweep_dir} holds no Hydra job (no */.hydra/overrides.yaml): is it a multirun directory?")
    jobs = [read_job(sweep_dir, p) for p in paths]
    ds = sweep_dataset(jobs, sweep_dir)
    table = summary_frame(jobs)
    if ds.sizes.get("run", 0) and "circulation_index" in ds:
        from steamlab.studies.claims import onset_steps

        ds = ds.assign_coords(onset_step=onset_steps(ds))
        onset = dict(zip(ds["run"].values, ds["onset_step"].values))
        table["onset_step"] = [onset.get(j, np.nan) for j in table["job"]]
    study = _study_name(jobs)
    text = None
    if study:  # a study with its own collection step (studies.STUDY_COLLECTORS) adds columns and a report
        from steamlab.studies.claims import STUDY_COLLECTORS

        if study in STUDY_COLLECTORS:
            table, ds, text = STUDY_COLLECTORS[study](table, ds, jobs, sweep_dir)
    _write_atomic(sweep_dir / SUMMARY, lambda p: table.to_csv(p, index=False))
    nc = sweep_dir / SWEEP_NC
    if ds.sizes.get("run", 0):
        _write_atomic(nc, lambda p: ds.to_netcdf(p, engine="netcdf4", format="NETCDF4"))
    elif nc.exists():
        nc.unlink()  # a stale one from an earlier collection
    if study and ds.sizes.get("run", 0) and text is None:
        from steamlab.studies.claims import CLAIMS, report

        if study in CLAIMS:
            text = report(study, ds)
    if text is not None:
        _write_atomic(sweep_dir / "report.md", lambda p: Path(p).write_text(text))
    from steamlab.studies.tuning import collect_tuning, is_tuning

    if is_tuning(sweep_dir):  # hydra/sweeper=optuna: the study's trials, best parameters and pictures
        collect_tuning(sweep_dir)
    return table, ds


def _study_name(jobs: list[Job]) -> str | None:
    """The ``study`` key of the jobs' composed config (.hydra/config.yaml), if any."""
    import yaml

    for j in jobs:
        f = j.path / ".hydra" / "config.yaml"
        if f.exists():
            return (yaml.safe_load(f.read_text()) or {}).get("study")
    return None
