"""A ready-to-render Blender scene of a run's saved frames (``steamlab-export RUN_DIR --blend``).

The host side: it writes the VDB sequence (:mod:`steamlab.records.vdb`) where it is missing or
older than ``fields.nc``, chooses the density multiplier from the data, writes the scene's
parameters to ``SCENE.json`` beside the .blend and runs Blender headless on
:mod:`steamlab.records.blender_scene` (the script inside Blender, which builds and saves the
scene and renders a frame if asked).

**The density multiplier.**  Cycles' Principled Volume takes the density input (the
multiplier m) times the ``density`` grid (the steam) as the extinction coefficient per world
unit, so a ray's optical depth is m times the integral of the steam along it.  m is chosen so
that the densest column along y (the direction both cameras look along), over all saved
frames, has optical depth ``optical_depth`` (default 3, 95% of the light stopped):
m = optical_depth / max over frames, x and z of sum_y steam h.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

SCRIPT = Path(__file__).with_name("blender_scene.py")
CAMERAS = ("perspective", "ortho")
INSTALL_HINT = (
    "install Blender 2.83 or later (Debian/Ubuntu: apt-get install blender; elsewhere "
    "https://www.blender.org/download/) or give its executable with --blender PATH or $STEAMLAB_BLENDER"
)


class BlenderUnavailable(RuntimeError):
    """No Blender executable was found."""


class BlenderFailed(RuntimeError):
    """Blender ran but did not build (or render) the scene."""


@dataclass
class BlendResult:
    """What :func:`build_blend` made: the .blend, its SCENE.json, the PNG (or None), the multiplier
    (per world unit per steam unit), the largest y column integral of steam, the VDB files (and
    whether they were written now), the Blender executable and its version line."""

    blend: Path
    scene: Path
    png: Path | None
    density_multiplier: float
    column_max: float
    vdb_files: list[Path]
    vdb_written: bool
    blender: str
    version: str


def find_blender(explicit: str | None = None) -> str:
    """The Blender executable: ``explicit``, else ``$STEAMLAB_BLENDER``, else ``blender`` on PATH."""
    name = explicit or os.environ.get("STEAMLAB_BLENDER") or "blender"
    path = shutil.which(name)
    if path is None:
        where = f"{name!r} is not an executable" if (explicit or os.environ.get("STEAMLAB_BLENDER")) else "not on PATH"
        raise BlenderUnavailable(f"Blender not found ({where}): {INSTALL_HINT}")
    return path


def column_max(fields) -> float:
    """Largest integral of ``steam`` along y, sum_y steam h, over all frames and (x, z) columns of
    ``fields`` (an open fields.nc dataset): in steam units times length (grid units, or kg m-2)."""
    h = float(fields.attrs.get("cell_size", 1.0))
    best = 0.0
    for it in range(fields.sizes["time"]):
        best = max(best, float(fields["steam"].isel(time=it).sum("y_c").max()) * h)
    return best


def density_multiplier(fields, optical_depth: float = 3.0) -> tuple[float, float]:
    """(m, column maximum): m gives the densest y column ``optical_depth`` (1 if there is no steam)."""
    c = column_max(fields)
    return (optical_depth / c if c > 0 else 1.0), c


def domain_bounds(fields) -> tuple[list[float], list[float]]:
    """The domain's box (lower and upper corner, x y z, in the run's length unit) from the cell centres."""
    h = float(fields.attrs.get("cell_size", 1.0))
    lo = [float(fields[c][0]) - h / 2 for c in ("x_c", "y_c", "z_c")]
    hi = [float(fields[c][-1]) + h / 2 for c in ("x_c", "y_c", "z_c")]
    return lo, hi


def current_vdb(fields_file: Path, vdb_dir: Path, steps: list[int]) -> list[Path] | None:
    """The VDB files of ``vdb_dir`` if its frames.json lists exactly ``steps`` and every file is at
    least as new as ``fields_file``; None if they must be (re)written."""
    try:
        meta = json.loads((vdb_dir / "frames.json").read_text())
        files = [vdb_dir / fr["file"] for fr in meta["frames"]]
        if [fr["step"] for fr in meta["frames"]] != steps:
            return None
        newest_input = fields_file.stat().st_mtime
        if all(p.stat().st_mtime >= newest_input for p in files):
            return files
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return None


def build_blend(
    source,
    out=None,
    *,
    camera: str = "perspective",
    samples: int = 16,
    resolution: tuple[int, int] = (480, 360),
    optical_depth: float = 3.0,
    density: float | None = None,
    render: int | None = None,
    margin: float = 0.1,
    sun: float = 10.0,
    world: float = 0.3,
    blender: str | None = None,
    rewrite_vdb: bool = False,
    grids=None,
    isolate: bool = True,
    timeout: float | None = None,
) -> BlendResult:
    """Build ``out`` (default ``<run dir>/blender/steam.blend``) from ``source`` (a run directory or
    its fields.nc); with ``render`` = n also ``<out stem>_<n>.png``, Blender frame n (file n).
    ``density`` overrides the multiplier chosen from ``optical_depth``; ``margin`` is the free
    fraction around the domain in the image.  ``isolate`` is passed on to the VDB export."""
    import xarray as xr

    from steamlab.records.vdb import GRIDS, export_vdb, fields_path

    if camera not in CAMERAS:
        raise ValueError(f"unknown camera {camera!r}; choose {' or '.join(CAMERAS)}")
    if samples < 1 or min(resolution) < 1 or optical_depth <= 0 or (density is not None and density < 0):
        raise ValueError("samples and the resolution must be positive, the optical depth > 0, the density >= 0")
    if sun < 0 or world < 0 or margin < 0:
        raise ValueError("the sun's strength, the world's grey and the margin must be >= 0")
    if render is not None and render < 1:
        raise ValueError(f"--render takes a frame number from 1 (file steam_0001.vdb), not {render}")
    exe = find_blender(blender)
    f = fields_path(source)
    out = Path(out) if out is not None else f.parent / "blender" / "steam.blend"
    if out.suffix != ".blend":
        raise ValueError(f"the output {out} should end in .blend")
    with xr.open_dataset(f) as ds:
        steps = [int(s) for s in ds["step"].values]
        m, cmax = density_multiplier(ds, optical_depth)
        lo, hi = domain_bounds(ds)
        h = float(ds.attrs.get("cell_size", 1.0))
    if not steps:
        raise ValueError(f"{f} holds no frame")
    if density is not None:
        m = density
    vdb_dir = f.parent / "vdb"
    files = None if rewrite_vdb else current_vdb(f, vdb_dir, steps)
    written = files is None
    if written:
        grids = tuple(grids or GRIDS)
        if "density" not in grids:
            raise ValueError("the Blender scene needs the grid density: add it to --grids")
        files = export_vdb(f, vdb_dir, grids, isolate=isolate)
    if render is not None and render > len(files):
        raise ValueError(f"--render {render}: the sequence has frames 1..{len(files)}")
    png = out.with_name(f"{out.stem}_{render:04d}.png") if render is not None else None
    cfg = {
        "vdb_files": [str(p.resolve()) for p in files],
        "steps": steps,
        "blend": str(out.resolve()),
        "bounds": [lo, hi],
        "voxel_size": h,
        "density_multiplier": m,
        "column_max": cmax,
        "optical_depth": optical_depth if density is None else m * cmax,
        "camera": camera,
        "margin": margin,
        "sun": sun,
        "world": world,
        "samples": int(samples),
        "resolution": [int(resolution[0]), int(resolution[1])],
        "render": render,
        "png": str(png.resolve()) if png is not None else None,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    scene = out.with_suffix(".json")
    scene.write_text(json.dumps(cfg, indent=2))
    if png is not None and png.exists():
        png.unlink()  # so that a stale image cannot pass for this render
    cmd = [exe, "-b", "--factory-startup", "--python-exit-code", "3", "--python", str(SCRIPT), "--", str(scene)]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise BlenderFailed(f"Blender did not finish in {timeout} s") from exc
    except OSError as exc:
        raise BlenderUnavailable(f"Blender ({exe}) could not start ({exc}): {INSTALL_HINT}") from exc
    tagged = [ln for ln in (r.stderr + r.stdout).splitlines() if "steamlab-blender: error: " in ln]
    if r.returncode != 0 or tagged or not out.exists() or (png is not None and not png.exists()):
        if tagged:
            msg = tagged[-1].split("steamlab-blender: error: ", 1)[1]
        else:
            tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-15:])
            msg = f"Blender exited with {r.returncode}; its last lines:\n{tail}"
        raise BlenderFailed(msg)
    version = next((ln.strip() for ln in r.stdout.splitlines() if ln.startswith("Blender ")), "Blender (version?)")
    return BlendResult(out, scene, png, m, cmax, files, written, exe, version)
