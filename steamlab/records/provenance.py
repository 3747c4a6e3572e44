"""Provenance attributes written into every NetCDF file (docs/outputs.md#provenance)."""

from __future__ import annotations

import json
import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import steamlab

PACKAGES = ("numpy", "numba", "xarray", "netCDF4", "hydra-core", "omegaconf", "pandas")


def _git(*args: str) -> str | None:
    root = Path(steamlab.__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def versions() -> dict[str, str]:
    v = {"python": platform.python_version(), "steamlab": steamlab.__version__}
    for p in PACKAGES:
        try:
            v[p] = version(p)
        except PackageNotFoundError:
            v[p] = "not installed"
    return v


def provenance(config_yaml: str, choices: dict, overrides: list, seed: int) -> dict[str, str | int]:
    """Global attributes: only str and int values (netCDF attributes cannot hold dicts or bools)."""
    commit = _git("rev-parse", "HEAD")
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "config_yaml": config_yaml,
        "choices_json": json.dumps(choices, sort_keys=True),
        "overrides_json": json.dumps(list(overrides)),
        "git_commit": commit or "unknown",
        "git_dirty": "unknown" if dirty is None else ("true" if dirty else "false"),
        "steamlab_version": steamlab.__version__,
        "versions_json": json.dumps(versions(), sort_keys=True),
        "seed": int(seed),
        "Conventions": "CF-1.8",
        "source": "steamlab",
    }
