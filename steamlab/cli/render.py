"""``steamlab-render RUN_DIR [render overrides]``: re-render a saved run's steam without simulating."""

from __future__ import annotations

import sys
from pathlib import Path

from steamlab.core.config import ConfigError
from steamlab.core.registry import PluginError


def render_main(argv=None) -> None:
    """``steamlab-render RUN_DIR_OR_FIELDS_NC [render overrides]``: re-render saved fields."""
    import argparse

    ap = argparse.ArgumentParser(
        prog="steamlab-render",
        description="Render the steam of a saved fields.nc (or a run directory) to PNG frames and an "
        "animation, with any render settings, without re-simulating.",
    )
    ap.add_argument("source", help="a run directory or its fields.nc")
    ap.add_argument(
        "overrides",
        nargs="*",
        help="render settings as Hydra overrides, e.g. render.width=256 render.g=0.6 (render=raycast is implied)",
    )
    ap.add_argument("--out", default=None, help="output directory (default: <run dir>/render)")
    ap.add_argument("--fps", type=int, default=12, help="animation frames per second (default 12)")
    a = ap.parse_args(argv)
    from steamlab.records.render_saved import render_saved

    try:
        out = render_saved(Path(a.source), a.overrides, Path(a.out) if a.out else None, a.fps)
    except (ConfigError, PluginError, ValueError, FileNotFoundError) as exc:
        print(f"steamlab-render: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    print(f"frames and animation in {out}")
