"""Collection of a tuning sweep (``hydra/sweeper=optuna``; docs/tuning.md#collection).

A sweep directory is a tuning sweep when it holds ``optuna.yaml``, which the sweeper writes: the
study's storage and name.  Everything is read from the study (every process's trials, when
several shared it) and from the job directories of this sweep:

- ``tuning.json``: ``best_params``, ``best_value``, ``best_trial``, ``best_job_dir``, the counts
  by state, the parameter importances, and every trial (number, state, value, params, its job
  directory when it is in this sweep);
- ``tuning.md``: the same for reading, with the pictures;
- ``tuning_history.png``: each trial's loss and the best so far;
- ``tuning_importance.png``: the parameters' importances (Optuna's fANOVA, seeded);
- ``tuning_frames.png``: the best run's saved steam beside the target's (``objective=reference``),
  ray cast from their ``fields.nc`` at up to four shared snapshot times.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

SPEC = "optuna.yaml"
JSON = "tuning.json"
REPORT = "tuning.md"
HISTORY = "tuning_history.png"
IMPORTANCE = "tuning_importance.png"
FRAMES = "tuning_frames.png"


def is_tuning(sweep_dir: Path) -> bool:
    return (Path(sweep_dir) / SPEC).is_file()


def _spec(sweep_dir: Path) -> dict:
    import yaml

    return yaml.safe_load((Path(sweep_dir) / SPEC).read_text()) or {}


def load_study(sweep_dir: Path):
    """The Optuna study of the tuning sweep in ``sweep_dir`` (from its optuna.yaml)."""
    from hydra_plugins.steamlab_optuna_sweeper.steamlab_optuna_sweeper import load_study as _load

    return _load(sweep_dir)


def _number(v):
    """A JSON-safe float (None for NaN or infinity)."""
    return float(v) if v is not None and math.isfinite(float(v)) else None


def collect_tuning(sweep_dir: Path) -> dict:
    """Write tuning.json, tuning.md and the pictures into ``sweep_dir``; return tuning.json's content."""
    import optuna

    sweep_dir = Path(sweep_dir)
    spec = _spec(sweep_dir)
    study = load_study(sweep_dir)
    trials = study.get_trials(deepcopy=False)
    done = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    rows = []
    for t in trials:
        job = sweep_dir / str(t.number)
        rows.append(
            {
                "number": t.number,
                "state": t.state.name,
                "value": _number(t.value),
                "params": dict(t.params),
                "job_dir": str(job) if job.is_dir() else None,
            }
        )
    best = study.best_trial if done else None
    importances = {}
    if best is not None and len(best.params) > 1 and len(done) > 1:
        evaluator = optuna.importance.FanovaImportanceEvaluator(seed=0)
        found = optuna.importance.get_param_importances(study, evaluator=evaluator)
        importances = {k: float(v) for k, v in found.items()}
    counts = {}
    for t in trials:
        counts[t.state.name] = counts.get(t.state.name, 0) + 1
    best_dir = sweep_dir / str(best.number) if best is not None else None
    out = {
        "study_name": spec.get("study_name"),
        "storage": spec.get("storage"),
        "direction": study.direction.name.lower(),
        "sampler": spec.get("sampler"),
        "seed": spec.get("seed"),
        "n_trials_requested": spec.get("n_trials"),
        "counts": counts,
        "best_trial": best.number if best is not None else None,
        "best_value": _number(best.value) if best is not None else None,
        "best_params": dict(best.params) if best is not None else {},
        "best_job_dir": str(best_dir) if best_dir is not None and best_dir.is_dir() else None,
        "importances": importances,
        "search_space": spec.get("space"),
        "trials": rows,
    }
    pictures = [_history(sweep_dir, rows, out["direction"])]
    if importances:
        pictures.append(_importance(sweep_dir, importances))
    frames = _frames(sweep_dir, out["best_job_dir"], best.number if best is not None else None)
    if frames is not None:
        pictures.append(frames)
    out["pictures"] = [p.name for p in pictures]
    from steamlab.studies.collect import _write_atomic

    text = json.dumps(out, indent=2, sort_keys=True)
    _write_atomic(sweep_dir / JSON, lambda p: Path(p).write_text(text))
    report = _report(out)
    _write_atomic(sweep_dir / REPORT, lambda p: Path(p).write_text(report))
    return out


def _history(sweep_dir: Path, rows: list[dict], direction: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [(r["number"], r["value"]) for r in rows if r["state"] == "COMPLETE" and r["value"] is not None]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if done:
        n, v = np.array(done).T
        best = np.minimum.accumulate(v) if direction == "minimize" else np.maximum.accumulate(v)
        ax.plot(n, v, "o", ms=4, color="0.5", label="trial")
        ax.step(n, best, where="post", color="C3", label="best so far")
        if direction == "minimize" and (v > 0).all():
            ax.set_yscale("log")
        ax.legend()
    failed = [r["number"] for r in rows if r["state"] == "FAIL"]
    if failed:
        ax.plot(failed, [ax.get_ylim()[1]] * len(failed), "x", color="C0", label="failed")
    ax.set_xlabel("trial")
    ax.set_ylabel("loss" if direction == "minimize" else "value")
    ax.set_title("optimisation history")
    fig.tight_layout()
    path = sweep_dir / HISTORY
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _importance(sweep_dir: Path, importances: dict[str, float]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(importances)[::-1]
    fig, ax = plt.subplots(figsize=(6, 0.5 + 0.5 * len(names)))
    ax.barh(names, [importances[k] for k in names], color="C0")
    ax.set_xlabel("importance (fANOVA)")
    ax.set_xlim(0, 1)
    fig.tight_layout()
    path = sweep_dir / IMPORTANCE
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _frames(sweep_dir: Path, best_dir: str | None, number: int | None) -> Path | None:
    """The best run's steam beside the target's, ray cast at up to four shared snapshot times;
    None when the best job is not in this sweep or scores against no reference run."""
    if best_dir is None:
        return None
    best_dir = Path(best_dir)
    try:
        target = json.loads((best_dir / "result.json").read_text())["objective"]["target"]
    except (OSError, KeyError, TypeError, ValueError):
        return None
    runs = [("target", Path(target)), (f"best (trial {number})", best_dir)]
    if not all((d / "fields.nc").is_file() for _, d in runs):
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import netCDF4

    from steamlab.api import compose
    from steamlab.records.render_saved import saved_renderer

    saved = {}
    for label, d in runs:
        with netCDF4.Dataset(d / "fields.nc") as ds:
            saved[label] = [int(s) for s in ds["step"][:]]
    steps = sorted(set.intersection(*(set(v) for v in saved.values())) - {0})
    if not steps:
        return None
    pick = sorted({steps[int(round(i))] for i in np.linspace(0, len(steps) - 1, min(4, len(steps)))})
    render_cfg = compose(["render=raycast"]).render
    images = {}
    for label, d in runs:  # only the snapshots drawn
        with netCDF4.Dataset(d / "fields.nc") as ds:
            grid, renderer = saved_renderer(ds, render_cfg)
            images[label] = {
                s: renderer.render(grid, np.asarray(ds["steam"][saved[label].index(s)], dtype=np.float64), None)
                for s in pick
            }
    fig, axes = plt.subplots(2, len(pick), figsize=(2.6 * len(pick), 5.4), squeeze=False)
    for r, (label, _) in enumerate(runs):
        for c, s in enumerate(pick):
            ax = axes[r][c]
            ax.imshow(images[label][s])
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{label}, step {s}", fontsize=9)
    fig.tight_layout()
    path = sweep_dir / FRAMES
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _report(t: dict) -> str:
    lines = [
        f"# Tuning: study {t['study_name']}",
        "",
        f"Sampler {t['sampler']} (seed {t['seed']}), direction {t['direction']}, "
        f"{sum(t['counts'].values())} trials of {t['n_trials_requested']} requested: "
        + ", ".join(f"{n} {s.lower()}" for s, n in sorted(t["counts"].items()))
        + f"; storage `{t['storage']}`.",
        "",
    ]
    if t["best_trial"] is None:
        lines += ["No trial has completed.", ""]
    else:
        lines += [f"**Best: trial {t['best_trial']}, value {t['best_value']:.6g}**", ""]
        lines += ["| parameter | best | importance |", "|---|---|---|"]
        for k, v in t["best_params"].items():
            imp = t["importances"].get(k)
            lines.append(
                f"| `{k}` | {v:.6g} | {'' if imp is None else f'{imp:.2f}'} |"
                if isinstance(v, float)
                else f"| `{k}` | {v} | {'' if imp is None else f'{imp:.2f}'} |"
            )
        lines.append("")
        done = sorted(
            (r for r in t["trials"] if r["value"] is not None),
            key=lambda r: r["value"],
            reverse=t["direction"] == "maximize",
        )
        keys = list(t["best_params"])
        lines += ["The ten best trials:", "", "| trial | value | " + " | ".join(f"`{k}`" for k in keys) + " |"]
        lines.append("|---|---|" + "---|" * len(keys))
        for r in done[:10]:
            vals = [r["params"].get(k) for k in keys]
            cells = [f"{v:.6g}" if isinstance(v, float) else str(v) for v in vals]
            lines.append(f"| {r['number']} | {r['value']:.6g} | " + " | ".join(cells) + " |")
        lines.append("")
    for p in t["pictures"]:
        lines += [f"![{p[:-4]}]({p})", ""]
    return "\n".join(lines)
