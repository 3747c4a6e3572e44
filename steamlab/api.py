"""A Python API over the same Hydra configs as the command line (for notebooks and tests)."""
from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig


def compose(overrides: list[str] | None = None) -> DictConfig:
    """The composed config of ``steamlab <overrides>`` (Hydra's compose API, same schemas)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from .config import store

    store()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="steamlab.conf", version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides or []))


def run(cfg: DictConfig, out_dir: str | Path) -> Path:
    """Run ``cfg`` into ``out_dir`` (created); returns the directory."""
    from .simulation import run_simulation

    out = Path(out_dir)
    run_simulation(cfg, out)
    return out


def open_run(path: str | Path) -> dict:
    """The run's xarray datasets: {'diagnostics': ..., 'fields': ...}."""
    from .io.netcdf import open_run as _open

    return _open(path)
