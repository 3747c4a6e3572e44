"""``steamlab-export RUN_DIR --vdb``: a run's saved frames as OpenVDB files."""

from __future__ import annotations

import sys
from pathlib import Path


def export_main(argv=None) -> None:
    """``steamlab-export RUN_DIR --vdb``: the saved frames as OpenVDB files for Blender and Houdini."""
    import argparse

    from steamlab.records.vdb import GRIDS, VdbUnavailable, export_vdb

    ap = argparse.ArgumentParser(
        prog="steamlab-export",
        description="Export a run's saved frames (fields.nc) to the tools artists use: --vdb writes one "
        "OpenVDB file per frame with the float grids density (the steam), temperature and vapor.",
    )
    ap.add_argument("source", help="a run directory or its fields.nc")
    ap.add_argument("--vdb", action="store_true", help="write OpenVDB files (the one format so far)")
    ap.add_argument("--out", default=None, help="output directory (default: <run dir>/vdb)")
    ap.add_argument(
        "--grids", default=",".join(GRIDS), help=f"comma-separated grids to write, of {', '.join(GRIDS)} (default: all)"
    )
    a = ap.parse_args(argv)
    if not a.vdb:
        ap.error("choose a format: --vdb")
    try:
        paths = export_vdb(
            Path(a.source), Path(a.out) if a.out else None, tuple(g for g in a.grids.split(",") if g), isolate=False
        )  # this process does nothing else
    except (ValueError, FileNotFoundError, VdbUnavailable, OSError) as exc:
        print(f"steamlab-export: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    if not paths:
        print("steamlab-export: fields.nc holds no frame", file=sys.stderr)
        raise SystemExit(2)
    print(f"{len(paths)} VDB files in {paths[0].parent} ({paths[0].name} ... {paths[-1].name})")
