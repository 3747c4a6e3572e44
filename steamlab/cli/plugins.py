"""``steamlab-plugins [KIND] [--json]``: every registered plugin with its parameters and defaults."""

from __future__ import annotations

import os
import sys


def plugins_main(argv=None) -> None:
    """``steamlab-plugins [KIND] [--json]``: every registered plugin with its parameters and defaults."""
    import argparse
    import json

    from steamlab.api import format_plugins, plugins
    from steamlab.core.registry import KINDS

    ap = argparse.ArgumentParser(
        prog="steamlab-plugins",
        description="List every registered plugin (built-in and from installed packages) "
        "with its parameters and their defaults.",
    )
    ap.add_argument("kind", nargs="?", choices=KINDS, help="only this kind")
    ap.add_argument("--json", action="store_true", help="print JSON instead of text")
    a = ap.parse_args(argv)
    listing = plugins(a.kind)
    try:
        print(json.dumps(listing, indent=2, default=str) if a.json else format_plugins(listing))
        sys.stdout.flush()
    except BrokenPipeError:  # `steamlab-plugins | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
