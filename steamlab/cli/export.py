"""``steamlab-export RUN_DIR --vdb | --blend``: a run's saved frames as OpenVDB files, and as a Blender scene."""

from __future__ import annotations

import sys
from pathlib import Path

BLEND_DEFAULTS = {
    "camera": "perspective",
    "samples": 16,
    "resolution": (480, 360),
    "optical_depth": 3.0,
    "density": None,
    "render": None,
    "sun": 10.0,
    "world": 0.3,
    "blender": None,
}


def _resolution(text: str) -> tuple[int, int]:
    import argparse

    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT, e.g. 480x360") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: width and height must be positive")
    return w, h


def _positive_int(text: str) -> int:
    import argparse

    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be 1 or more")
    return n


def _nonnegative(text: str) -> float:
    import argparse

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not v >= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be >= 0")
    return v


def export_main(argv=None) -> None:
    """``steamlab-export RUN_DIR --vdb``: the saved frames as OpenVDB files for Blender and Houdini;
    ``--blend``: also a ready-to-render Blender scene of them, built by Blender headless."""
    import argparse

    from steamlab.records.vdb import GRIDS, VdbUnavailable, export_vdb

    ap = argparse.ArgumentParser(
        prog="steamlab-export",
        description="Export a run's saved frames (fields.nc) to the tools artists use: --vdb writes one "
        "OpenVDB file per frame with the float grids density (the steam), temperature and vapor; --blend "
        "builds <run dir>/blender/steam.blend from them (writing them first if they are missing or older "
        "than fields.nc) by running Blender headless.",
    )
    ap.add_argument("source", help="a run directory or its fields.nc")
    ap.add_argument("--vdb", action="store_true", help="write OpenVDB files (again, with --blend)")
    ap.add_argument("--blend", action="store_true", help="build a Blender scene of the VDB sequence")
    ap.add_argument(
        "--out",
        default=None,
        help="with --vdb alone: the output directory (default <run dir>/vdb); with --blend: the .blend "
        "(default <run dir>/blender/steam.blend; the VDB files then go to <run dir>/vdb)",
    )
    ap.add_argument(
        "--grids", default=None, help=f"comma-separated grids to write, of {', '.join(GRIDS)} (default: all)"
    )
    b = ap.add_argument_group("--blend options")
    b.add_argument(
        "--camera",
        choices=("perspective", "ortho"),
        help="perspective from the front and above (default), or orthographic looking along +y at the x-z plane",
    )
    b.add_argument("--samples", type=_positive_int, help="Cycles samples per pixel (default 16)")
    b.add_argument("--resolution", type=_resolution, help="image size WIDTHxHEIGHT in pixels (default 480x360)")
    b.add_argument(
        "--optical-depth",
        type=_nonnegative,
        help="optical depth of the densest y column over all frames, which sets the density multiplier (default 3)",
    )
    b.add_argument("--density", type=_nonnegative, help="the density multiplier itself (overrides --optical-depth)")
    b.add_argument("--sun", type=_nonnegative, help="the sun's strength in W m-2 (default 10)")
    b.add_argument("--world", type=_nonnegative, help="the background's linear grey, 0..1 (default 0.3)")
    b.add_argument(
        "--render",
        type=_positive_int,
        metavar="FRAME",
        help="also render Blender frame FRAME "
        "(file FRAME of the sequence, from 1) to <blend stem>_FRAME.png beside the .blend",
    )
    b.add_argument("--blender", default=None, help="the Blender executable (default $STEAMLAB_BLENDER or blender)")
    a = ap.parse_args(argv)
    if not (a.vdb or a.blend):
        ap.error("choose a format: --vdb or --blend")
    given = [k for k in BLEND_DEFAULTS if getattr(a, k) is not None]
    if given and not a.blend:
        ap.error(f"--{given[0].replace('_', '-')} is an option of --blend")
    if a.optical_depth == 0:
        ap.error("--optical-depth must be > 0 (use --density 0 for an empty volume)")
    grids = tuple(g for g in (a.grids or ",".join(GRIDS)).split(",") if g)
    unknown = [g for g in grids if g not in GRIDS]
    if unknown:
        ap.error(f"unknown grid(s) {', '.join(unknown)}; allowed: {', '.join(GRIDS)}")
    if a.blend and "density" not in grids:
        ap.error("--blend needs the grid density: add it to --grids")
    if a.blend:  # before any writing: no Blender, nothing done
        from steamlab.records.blend import BlenderUnavailable, find_blender

        try:
            a.blender = find_blender(a.blender)
        except BlenderUnavailable as exc:
            print(f"steamlab-export: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
    if a.vdb:
        try:
            paths = export_vdb(
                Path(a.source),
                None if a.blend or not a.out else Path(a.out),
                grids,
                isolate=False,  # this process does nothing else
            )
        except (ValueError, FileNotFoundError, VdbUnavailable, OSError) as exc:
            print(f"steamlab-export: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
        if not paths:
            print("steamlab-export: fields.nc holds no frame", file=sys.stderr)
            raise SystemExit(2)
        print(f"{len(paths)} VDB files in {paths[0].parent} ({paths[0].name} ... {paths[-1].name})")
    if a.blend:
        _blend(a, grids)


def _blend(a, grids) -> None:
    from steamlab.records.blend import BlenderFailed, BlenderUnavailable, build_blend
    from steamlab.records.vdb import VdbUnavailable

    opts = {k: (getattr(a, k) if getattr(a, k) is not None else v) for k, v in BLEND_DEFAULTS.items()}
    try:
        r = build_blend(
            Path(a.source), Path(a.out) if a.out else None, grids=grids, rewrite_vdb=False, isolate=False, **opts
        )
    except (ValueError, FileNotFoundError, VdbUnavailable, BlenderUnavailable, OSError) as exc:
        print(f"steamlab-export: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    except BlenderFailed as exc:
        print(f"steamlab-export: Blender failed: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    tau = r.density_multiplier * r.column_max
    if r.vdb_written:
        print(f"{len(r.vdb_files)} VDB files in {r.vdb_files[0].parent} (written for the scene)")
    print(
        f"{r.blend}: {len(r.vdb_files)} frames, density multiplier {r.density_multiplier:.4g} (densest y column: "
        f"optical depth {tau:.3g}), {opts['camera']} camera, {r.version}; parameters in {r.scene}"
    )
    if r.png is not None:
        print(f"frame {opts['render']}: {r.png}")
