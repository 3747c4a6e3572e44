"""``steamlab [overrides]``: one run (``-m`` for a multirun); exit 2 on bad input, 3 on an unstable run."""

from __future__ import annotations

import logging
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
    from steamlab.core.warmup import CompileHelper, cache_is_cold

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
    helper = CompileHelper(cfg, not multirun and bool(cfg.run.get("compile_helper", True)))
    if cache_is_cold():  # a first run: the helper builds and compiles while this one builds
        helper.start()
    try:
        return _build_and_run(cfg, out_dir, multirun, choices, overrides, helper)
    finally:
        helper.stop()


def _build_and_run(cfg, out_dir, multirun, choices, overrides, helper) -> dict | None:
    from steamlab.core.build import build_run
    from steamlab.core.guard import SimulationError
    from steamlab.core.loop import run_simulation
    from steamlab.records.outputs import write_result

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
        result = run_simulation(cfg, out_dir, choices, overrides, run=run, helper=helper)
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
def _hydra_main(cfg: DictConfig) -> float | None:
    """The run; returns its loss when an objective scores it (``+objective=NAME``), which Hydra's
    sweepers read (None for a run without one, or one that failed)."""
    result = _task(cfg)
    return None if result is None else result.get("loss")


GROUPS = ("advection", "diffusion", "pressure", "noise", "drag", "render", "scene", "objective")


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


# Hydra's launchers that live in extras: the package that brings each, and the extra
LAUNCHER_EXTRAS = {
    "submitit_slurm": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher", "submitit"),
    "submitit_local": ("hydra_plugins.hydra_submitit_launcher", "hydra-submitit-launcher", "submitit"),
    "ray": ("hydra_plugins.hydra_ray_launcher", "hydra-ray-launcher", "ray"),
}


def missing_launcher(args: list[str]) -> str | None:
    """The message for ``hydra/launcher=NAME`` whose package is not installed (Hydra would answer
    that the config is not found, without saying what to install); None if it is there."""
    import importlib.util

    for a in args:
        key, _, name = a.lstrip("+").partition("=")
        if key == "hydra/launcher" and name in LAUNCHER_EXTRAS:
            module, package, extra = LAUNCHER_EXTRAS[name]
            if importlib.util.find_spec(module) is None:
                return (
                    f"{a} needs the launcher {package}, which is not installed: pip install 'steamlab[{extra}]' "
                    f"(from a checkout: pip install '.[{extra}]'); hydra/launcher=joblib comes with steamlab"
                )
    return None


def main() -> None:
    """``steamlab``: the main job (Hydra app)."""
    msg = bad_group_override(sys.argv[1:]) or missing_launcher(sys.argv[1:])
    if msg:
        print(f"steamlab: bad configuration: {msg}", file=sys.stderr)
        raise SystemExit(2)
    _hydra_main()


if __name__ == "__main__":
    main()
