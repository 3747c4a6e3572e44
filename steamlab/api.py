"""A Python API over the same Hydra configs as the command line (for notebooks and tests)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig


def compose(overrides: list[str] | None = None) -> DictConfig:
    """The composed config of ``steamlab <overrides>`` (Hydra's compose API, same schemas)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from steamlab.core.config import store

    store()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="steamlab.conf", version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides or []))


def run(cfg: DictConfig | list[str] | None = None, out_dir: str | Path | None = None) -> Path:
    """Run ``cfg`` (a composed config, or a list of overrides to compose) and return its directory.

    The directory is ``out_dir``, else ``cfg.output.dir``, else ``outputs/<date>/<time>`` under
    the working directory, as on the command line.  Bad input raises before anything is written
    (ConfigError, PluginError or ValueError, naming the key); a run that goes unstable raises
    SimulationError after writing what it had."""
    import datetime as _dt

    from steamlab.core.build import build_run
    from steamlab.core.loop import run_simulation

    if cfg is None or isinstance(cfg, (list, tuple)):
        cfg = compose(list(cfg or []))
    if out_dir is None:
        out_dir = cfg.output.get("dir") or Path("outputs") / _dt.datetime.now().strftime("%Y-%m-%d/%H-%M-%S-%f")
    out = Path(out_dir)
    built = build_run(cfg)
    run_simulation(cfg, out, run=built)
    return out


def _param_rows(params_cls, values: dict) -> dict:
    import dataclasses

    rows = {}
    for f in dataclasses.fields(params_cls):
        if f.name == "name":
            continue
        if f.name in values:
            default = values[f.name]
        elif f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:  # type: ignore[misc]
            default = f.default_factory()  # type: ignore[misc]
        else:
            default = None
        t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        rows[f.name] = {"type": t, "default": default}
    return rows


def plugins(kind: str | None = None) -> dict[str, dict[str, dict]]:
    """Every registered plugin, by kind and name: its one-line ``doc``, its ``module``, whether it
    honours solid obstacles (``solids``, of its ``capabilities``; a scene with solids needs it
    of its advection, diffusion and pressure) and its ``params`` ({name: {"type", "default"}}), the
    defaults being those of its config file
    (``conf/<kind>/<name>.yaml``, or a third-party package's), as ``steamlab <kind>=<name>``
    composes them.  ``kind`` restricts the listing to one kind."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from steamlab.core.config import store
    from steamlab.core.protocols import capabilities
    from steamlab.core.registry import KINDS, PluginError, info, names

    if kind is not None and kind not in KINDS:
        raise PluginError(f"unknown plugin kind {kind!r}; kinds are {', '.join(KINDS)}")
    store()
    GlobalHydra.instance().clear()
    out: dict[str, dict[str, dict]] = {}
    with initialize_config_module(config_module="steamlab.conf", version_base="1.3"):
        for k in [kind] if kind else KINDS:
            out[k] = {}
            for name in names(k):
                pi = info(k, name)
                try:
                    values = OmegaConf.to_container(hydra_compose(config_name="config", overrides=[f"{k}={name}"])[k])
                except Exception:  # registered without a config file: the dataclass's defaults
                    values = {}
                out[k][name] = {
                    "doc": pi.doc,
                    "module": pi.cls.__module__,
                    "params": _param_rows(pi.params, values),
                    "solids": capabilities(pi.cls).solids,
                }
    GlobalHydra.instance().clear()
    return out


def format_plugins(listing: dict[str, dict[str, dict]]) -> str:
    """The listing of :func:`plugins` as text, one block per kind."""
    from steamlab.core.registry import OPTIONAL_KINDS

    lines = []
    for k, plugs in listing.items():
        plus = "+" if k in OPTIONAL_KINDS else ""
        lines.append(f"{k} ({len(plugs)}): choose with {plus}{k}=NAME, set with {k}.PARAM=VALUE")
        for name, p in plugs.items():
            solids = "  (honours solids)" if p.get("solids") and k in ("advection", "diffusion", "pressure") else ""
            lines.append(f"  {name:18s} {p['doc']}  [{p['module']}]{solids}")
            for pname, row in p["params"].items():
                lines.append(f"      {pname}: {row['type']} = {row['default']!r}")
        lines.append("")
    return "\n".join(lines)


def open_run(path: str | Path) -> dict:
    """The run's xarray datasets: {'diagnostics': ..., 'fields': ...}."""
    from steamlab.records.netcdf import open_run as _open

    return _open(path)
