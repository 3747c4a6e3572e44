"""Console scripts.  ``steamlab [overrides]``: one run (``-m`` for a multirun).

Nothing else imports this module.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from steamlab.core.config import ConfigError, store
from steamlab.core.registry import PluginError

store()
log = logging.getLogger("steamlab")


def _unwritable(out_dir: Path) -> str | None:
    """Why ``out_dir`` cannot be created or written into, or None if it can (probed with a file)."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".steamlab-write-probe"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        return exc.strerror or type(exc).__name__
    return None


def _task(cfg: DictConfig) -> dict | None:
    from steamlab.core.build import build_run
    from steamlab.core.guard import SimulationError
    from steamlab.core.loop import run_simulation
    from steamlab.records.outputs import write_result

    hc = HydraConfig.get()
    out_dir = Path(cfg.output.dir) if cfg.output.dir else Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    threads = int(cfg.run.numba_threads) or int(hc.launcher.get("cpus_per_task") or 0)  # submitit's cap
    if threads:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    if multirun:  # bars of parallel workers interleave
        cfg.run.progress = False
    choices = {k: v for k, v in hc.runtime.choices.items() if not k.startswith("hydra")}
    overrides = list(hc.overrides.task)
    try:
        run = build_run(cfg)
    except (ConfigError, PluginError, ValueError, TypeError) as exc:
        msg = f"steamlab: bad configuration: {exc}"
        print(msg, file=sys.stderr)
        if multirun:  # record the failure and let the other jobs go on
            out_dir.mkdir(parents=True, exist_ok=True)
            write_result(out_dir, {"status": "failed", "error": str(exc), "steps_completed": 0})
            return None
        raise SystemExit(2) from None
    bad_dir = _unwritable(out_dir)
    if bad_dir:
        key = "output.dir" if cfg.output.dir else "hydra.run.dir"
        print(
            f"steamlab: bad configuration: {key}={out_dir} is not writable ({bad_dir}); give a directory "
            "steamlab may create and write into",
            file=sys.stderr,
        )
        if multirun:
            return None
        raise SystemExit(2)
    try:
        result = run_simulation(cfg, out_dir, choices, overrides, run=run)
    except SimulationError as exc:
        print(f"steamlab: {exc}", file=sys.stderr)
        if multirun:
            return None
        raise SystemExit(3) from None
    t = result["timings"]
    log.info(
        "%s: %d steps in %.1f s (%.1f steps/s, median step %.1f ms), %d droplets, outputs in %s",
        cfg.scene.name,
        result["steps_completed"],
        t["seconds_total"],
        t["steps_per_second"],
        1e3 * t["median_seconds_step"],
        result["final"].get("particle_count", 0),
        out_dir,
    )
    return result


@hydra.main(version_base="1.3", config_path="pkg://steamlab.conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    _task(cfg)


GROUPS = ("advection", "diffusion", "pressure", "noise", "drag", "render", "scene")


def _group_choices(group: str) -> list[str]:
    if group == "scene":
        from importlib.resources import files

        return sorted(
            p.name[:-5] for p in files("steamlab.conf").joinpath("scene").iterdir() if p.name.endswith(".yaml")
        )
    from steamlab.core.registry import load_plugins, names

    load_plugins()
    return sorted(names(group))


def bad_group_override(args: list[str]) -> str | None:
    """The message for an override that gives a config group (a plugin kind or the scene) a
    value that is not a name (a number, a list, null), which Hydra would answer with a
    traceback; None if there is none.  Parse errors are left to Hydra, which reports them."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    cand = [a for a in args if "=" in a and not a.startswith("-")]
    try:
        parsed = OverridesParser.create().parse_overrides(cand)
    except Exception:
        return None
    for o in parsed:
        if o.key_or_group in GROUPS and not o.is_sweep_override() and not isinstance(o.value(), str):
            what = "scene" if o.key_or_group == "scene" else "plugin"
            return (
                f"{o.input_line} is not allowed: {o.key_or_group} takes a {what} name; choices: "
                f"{', '.join(_group_choices(o.key_or_group))}"
            )
    return None


def main() -> None:
    """``steamlab``: the main job (Hydra app)."""
    msg = bad_group_override(sys.argv[1:])
    if msg:
        print(f"steamlab: bad configuration: {msg}", file=sys.stderr)
        raise SystemExit(2)
    _hydra_main()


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


if __name__ == "__main__":
    main()
