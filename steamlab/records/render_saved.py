"""Re-rendering of saved fields (``steamlab-render``): the steam of every snapshot in fields.nc,
with the run's solid obstacles (its ``solid`` variable) where it has them."""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np

from steamlab.core.grid import MacGrid
from steamlab.records.frames import frame_path, make_animation, write_frame


def _scene_extinction(ds) -> float:
    """The saved run's scene.extinction (from its config in the file's attributes), else 4."""
    import yaml

    try:
        cfg = yaml.safe_load(ds.getncattr("config_yaml")) or {}
        return float(cfg.get("scene", {}).get("extinction", 4.0))
    except (AttributeError, ValueError, TypeError, yaml.YAMLError):
        return 4.0


def saved_renderer(ds, render_cfg):
    """(grid, renderer) for the snapshots of the open fields.nc ``ds``: its grid, the saved run's
    extinction and solids, the renderer of ``render_cfg`` (a ``render`` config that draws)."""
    from steamlab.core.registry import build

    nz, ny, nx = ds["steam"].shape[1:]
    h = float(ds.getncattr("cell_size")) if "cell_size" in ds.ncattrs() else 1.0
    grid = MacGrid(nx, ny, nz, h)
    solid = np.asarray(ds["solid"][:], dtype=np.uint8) if "solid" in ds.variables else None
    renderer = build("render", render_cfg, grid=grid, scene_extinction=_scene_extinction(ds), solid=solid)
    if not getattr(renderer, "enabled", False):
        raise ValueError(f"render={render_cfg.name} draws nothing; use render=raycast")
    return grid, renderer


def render_saved(source: Path, overrides: list[str], out: Path | None = None, fps: int = 12) -> Path:
    """Render every snapshot of ``source`` (a run directory or a fields.nc) into ``out``."""
    from steamlab.api import compose

    nc = source / "fields.nc" if source.is_dir() else source
    if not nc.exists():
        raise FileNotFoundError(f"no fields.nc at {nc}")
    out = Path(out) if out else nc.parent / "render"
    if not any(o.split("=")[0] == "render" for o in overrides):
        overrides = ["render=raycast", *overrides]
    cfg = compose(list(overrides))
    with netCDF4.Dataset(nc) as ds:
        grid, renderer = saved_renderer(ds, cfg.render)
        steps = ds["step"][:]
        frames = out / "frames"
        for t in range(len(steps)):
            steam = np.asarray(ds["steam"][t], dtype=np.float64)
            write_frame(renderer.render(grid, steam, None), frame_path(frames, int(steps[t])))
    make_animation(frames, out, fps)
    return out
