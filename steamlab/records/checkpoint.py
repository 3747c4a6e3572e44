"""Checkpoints: everything a run needs to continue bit for bit, in one ``.npz`` per step.

A checkpoint holds the state's fields (T, qv, steam, p, u, v, w, exact bits; and p_prev,
the pressure of the step before, when the solver extrapolates its warm start), the live
droplets, the step and the model time, and the run loop's water-budget accumulators.
Nothing else carries over between steps: the random numbers are a function of (seed,
step, cell), the emitter's noise a function of time, and every plugin's work array is
written before it is read in a step (the pressure solvers' warm start is ``p``, or made from
``p`` and ``p_prev``).  The
file is written to a temporary name and renamed, so a run killed while writing leaves
the previous checkpoint intact.  ``checkpoints/step_NNNNNNNN.npz`` in the run directory.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

FIELDS = ("T", "qv", "steam", "p", "u", "v", "w")
DROPLETS = ("x", "y", "z", "vx", "vy", "vz", "m")
FORMAT = 1


def checkpoint_path(run_dir: Path, step: int) -> Path:
    return Path(run_dir) / "checkpoints" / f"step_{step:08d}.npz"


def save_checkpoint(run_dir: Path, state, loop: dict, config_yaml: str) -> Path:
    """Write the checkpoint of ``state`` at its current step; ``loop`` holds the run loop's
    accumulators (floats).  Returns the file written."""
    path = checkpoint_path(run_dir, state.step)
    path.parent.mkdir(parents=True, exist_ok=True)
    d = state.droplets
    arrays = {f"field_{k}": getattr(state, k) for k in FIELDS}
    if state.p_prev is not None:
        arrays["field_p_prev"] = state.p_prev
    arrays |= {f"droplet_{k}": getattr(d, k)[: d.n] for k in DROPLETS}
    arrays |= {f"loop_{k}": np.float64(v) for k, v in loop.items()}
    meta = {"format": FORMAT, "step": state.step, "time": state.time, "n_droplets": d.n}
    arrays |= {f"meta_{k}": np.asarray(v) for k, v in meta.items()}
    arrays["meta_config"] = np.asarray(config_yaml)
    tmp = path.with_name(path.stem + ".tmp.npz")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def find_checkpoint(path) -> Path:
    """``path`` itself if it is a checkpoint file, else the latest checkpoint of the run
    directory ``path``; raises ValueError naming what is missing."""
    p = Path(path)
    if p.is_file():
        return p
    if p.is_dir():
        found = sorted((p / "checkpoints").glob("step_*[0-9].npz")) if (p / "checkpoints").is_dir() else []
        if found:
            return found[-1]
        raise ValueError(
            f"run.resume={path}: the run directory has no checkpoints/step_*.npz (was output.checkpoint_every > 0?)"
        )
    raise ValueError(f"run.resume={path}: no such checkpoint file or run directory")


def load_checkpoint(path) -> dict:
    """Read a checkpoint into a dict (fields, p_prev or None, droplets, loop, step, time, config); raises
    ValueError if the file is not a steamlab checkpoint."""
    p = find_checkpoint(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise ValueError(f"run.resume={path}: {p} is not a readable checkpoint ({exc})") from exc
    missing = [f"field_{k}" for k in FIELDS if f"field_{k}" not in data]
    if "meta_format" not in data or missing:
        raise ValueError(f"run.resume={path}: {p} is not a steamlab checkpoint (missing {missing or 'meta_format'})")
    return {
        "path": p,
        "step": int(data["meta_step"]),
        "time": float(data["meta_time"]),
        "n_droplets": int(data["meta_n_droplets"]),
        "config": str(data["meta_config"]),
        "fields": {k: data[f"field_{k}"] for k in FIELDS},
        "p_prev": data.get("field_p_prev"),
        "droplets": {k: data[f"droplet_{k}"] for k in DROPLETS},
        "loop": {k[5:]: float(v) for k, v in data.items() if k.startswith("loop_")},
    }


def restore(state, ck: dict) -> None:
    """Put a loaded checkpoint into ``state`` (same shapes and dtype, enough droplet capacity),
    or raise ValueError naming what differs."""
    src = ck["path"]
    for k in FIELDS:
        a, b = getattr(state, k), ck["fields"][k]
        if a.shape != b.shape or a.dtype != b.dtype:
            raise ValueError(
                f"run.resume={src}: field {k} is {b.dtype}{list(b.shape)} in the checkpoint but "
                f"{a.dtype}{list(a.shape)} in this run (grid.shape and run.precision must match)"
            )
    d = state.droplets
    n = ck["n_droplets"]
    if n > d.capacity:
        raise ValueError(
            f"run.resume={src}: the checkpoint holds {n} droplets, more than scene.max_particles={d.capacity}"
        )
    for k in FIELDS:
        getattr(state, k)[...] = ck["fields"][k]
    if state.p_prev is not None:  # a checkpoint without it (another solver, an older file): no history
        prev = ck.get("p_prev")
        state.p_prev[...] = prev if prev is not None and prev.shape == state.p.shape else state.p
    for k in DROPLETS:
        getattr(d, k)[:n] = ck["droplets"][k]
    d.n = n
    state.step = ck["step"]
    state.time = ck["time"]
