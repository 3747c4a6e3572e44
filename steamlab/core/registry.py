"""The plugin registry: ``register(kind, name)``, ``build(kind, cfg)``, ``names(kind)``.

Every swappable component (an advection scheme, a pressure solver, ...) is a class
registered under a *kind* (which is also its Hydra config group and its subpackage)
and a *name* (its config file, ``conf/<kind>/<name>.yaml``).  Each plugin declares a
parameter dataclass; that dataclass is stored in Hydra's ConfigStore as the schema of
its config file (``schema/<kind>/<name>``), so a misspelt key or a wrong type fails before a
run starts.  Plugins of other packages arrive through the entry-point group
``steamlab.plugins``: each entry point names a module whose import registers them.
Their config files come through the entry-point group ``steamlab.conf``: each entry
point names a package (``my_pkg.conf``) or a Hydra search-path string
(``pkg://my_pkg.conf``, ``file:///abs/dir``) whose ``<kind>/<name>.yaml`` files join the
config groups; steamlab's SearchPathPlugin appends them to the search path, after
steamlab's own ``conf/`` (see :func:`config_search_paths`).

A plugin may also answer to other names, e.g. the names it had before a rename, so that
old configs and checkpoints keep working: :func:`alias` (a class decorator above
:func:`register`).  An alias resolves to its plugin in :func:`info`, :func:`params_from_cfg`
and :func:`build` (the parameters then carry the plugin's own name); it is not a plugin of
its own, so :func:`names` and the listings leave it out (:func:`aliases` lists them).
"""

from __future__ import annotations

import dataclasses
import importlib
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, Callable

KINDS = ("advection", "diffusion", "pressure", "noise", "drag", "render", "objective")
OPTIONAL_KINDS = ("objective",)  # not in the default config: a run has one only with +kind=NAME
ENTRY_POINT_GROUP = "steamlab.plugins"
CONF_ENTRY_POINT_GROUP = "steamlab.conf"


@dataclass(frozen=True)
class PluginInfo:
    kind: str
    name: str
    cls: type
    params: type  # a dataclass

    @property
    def doc(self) -> str:
        """The docstring's first paragraph, on one line."""
        return " ".join((self.cls.__doc__ or "").strip().split("\n\n")[0].split())


_REGISTRY: dict[str, dict[str, PluginInfo]] = {k: {} for k in KINDS}
_ALIASES: dict[str, dict[str, str]] = {k: {} for k in KINDS}  # kind -> alias -> plugin name
_loaded = False


class PluginError(ValueError):
    """An unknown kind or plugin name, or parameters a plugin does not accept."""


def register(kind: str, name: str, params: type) -> Callable[[type], type]:
    """Class decorator: make ``cls`` the plugin ``name`` of ``kind`` with parameter dataclass ``params``."""
    if kind not in _REGISTRY:
        raise PluginError(f"unknown plugin kind {kind!r}; kinds are {', '.join(KINDS)}")
    if not dataclasses.is_dataclass(params):
        raise TypeError(f"params of {kind}/{name} must be a dataclass")
    if "name" not in {f.name for f in dataclasses.fields(params)}:
        raise TypeError(f"params dataclass of {kind}/{name} needs a field 'name'")

    def deco(cls: type) -> type:
        if name in _ALIASES[kind]:
            raise PluginError(f"{kind}/{name} is already an alias of {kind}/{_ALIASES[kind][name]}")
        prev = _REGISTRY[kind].get(name)
        if prev is not None and prev.cls is not cls:
            raise PluginError(f"{kind}/{name} registered twice ({prev.cls.__module__} and {cls.__module__})")
        _REGISTRY[kind][name] = PluginInfo(kind, name, cls, params)
        cls.plugin_kind = kind
        cls.plugin_name = name
        return cls

    return deco


def alias(kind: str, *old_names: str) -> Callable[[type], type]:
    """Class decorator, placed above :func:`register`: ``old_names`` select the same plugin.

    ``@alias("pressure", "masked_iccg")`` over ``@register("pressure", "masked_mic0", ...)``
    makes ``pressure=masked_iccg`` in a config (or a checkpoint's saved config) build
    masked_mic0.  An alias cannot be a registered name, nor an alias of another plugin.
    """

    def deco(cls: type) -> type:
        name = cls.__dict__.get("plugin_name")
        if cls.__dict__.get("plugin_kind") != kind or name is None:
            raise TypeError(
                f"alias({kind!r}, ...) must decorate a class registered as a {kind} plugin (above @register)"
            )
        for old in old_names:
            if old in _REGISTRY[kind]:
                raise PluginError(f"{kind}/{old} is a registered plugin; it cannot also be an alias of {kind}/{name}")
            prev = _ALIASES[kind].get(old)
            if prev is not None and prev != name:
                raise PluginError(f"{kind}/{old} is already an alias of {kind}/{prev}")
            _ALIASES[kind][old] = name
        return cls

    return deco


def load_plugins() -> None:
    """Import the built-in plugins and every module named in the ``steamlab.plugins`` entry points."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    importlib.import_module("steamlab.core.builtin")
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.value == "steamlab.core.builtin":
            continue
        importlib.import_module(ep.value)


def config_search_paths() -> list[tuple[str, str]]:
    """``(provider, search path)`` of every ``steamlab.conf`` entry point, sorted by entry-point name.

    An entry point's value is a package holding ``<kind>/<name>.yaml`` files (it becomes
    ``pkg://<value>``) or already a search-path string (``pkg://...``, ``file://...``).
    The provider, shown by ``--info searchpath``, is ``steamlab.conf:<entry point name>``.
    Steamlab's own ``conf/`` is not among them: it is the primary config path.
    """
    out = []
    for ep in sorted(entry_points(group=CONF_ENTRY_POINT_GROUP), key=lambda e: e.name):
        value = ep.value.strip()
        if value in ("steamlab.conf", "pkg://steamlab.conf"):
            continue
        out.append((f"{CONF_ENTRY_POINT_GROUP}:{ep.name}", value if "://" in value else f"pkg://{value}"))
    return out


def _kind(kind: str) -> dict[str, PluginInfo]:
    load_plugins()
    if kind not in _REGISTRY:
        raise PluginError(f"unknown plugin kind {kind!r}; kinds are {', '.join(KINDS)}")
    return _REGISTRY[kind]


def names(kind: str) -> list[str]:
    """Sorted names of the registered plugins of ``kind`` (aliases left out)."""
    return sorted(_kind(kind))


def aliases(kind: str) -> dict[str, str]:
    """The aliases of ``kind``: alias -> the name of the plugin it selects."""
    _kind(kind)
    return dict(sorted(_ALIASES[kind].items()))


def info(kind: str, name: str) -> PluginInfo:
    """The registered plugin ``name`` (or the one an alias ``name`` selects) of ``kind``."""
    plugins = _kind(kind)
    name = _ALIASES[kind].get(name, name)
    if name not in plugins:
        raise PluginError(
            f"unknown {kind} plugin {name!r}; registered {kind} plugins: {', '.join(sorted(plugins)) or '(none)'}"
        )
    return plugins[name]


def params_from_cfg(kind: str, cfg: Any) -> Any:
    """The plugin's parameter dataclass filled from ``cfg`` (a mapping or DictConfig with ``name``)."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        values = dataclasses.asdict(cfg)
    else:
        try:
            from omegaconf import DictConfig, OmegaConf

            if isinstance(cfg, DictConfig):
                cfg = OmegaConf.to_container(cfg, resolve=True)
        except ImportError:  # pragma: no cover
            pass
        values = dict(cfg)
    if "name" not in values:
        raise PluginError(f"{kind} config has no 'name'; registered: {', '.join(names(kind))}")
    pi = info(kind, values["name"])
    values["name"] = pi.name  # an alias becomes the plugin's own name
    allowed = {f.name for f in dataclasses.fields(pi.params)}
    unknown = sorted(set(values) - allowed)
    if unknown:
        raise PluginError(
            f"{kind}={pi.name} has no parameter(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}"
        )
    return pi.params(**values)


def build(kind: str, cfg: Any, **context: Any) -> Any:
    """Instantiate the plugin named by ``cfg.name`` of ``kind`` with its parameters.

    ``context`` is passed on to the constructor (e.g. the grid or the run's dt), so that a
    plugin can check its parameters against the run and refuse before any work starts.
    """
    params = params_from_cfg(kind, cfg)
    return info(kind, params.name).cls(params, **context)


def store_schemas() -> None:
    """Store every plugin's parameter dataclass in Hydra's ConfigStore as ``schema/<kind>/<name>``.

    A plugin's config file ``conf/<kind>/<name>.yaml`` starts with the defaults entry
    ``/schema/<kind>/<name>@_here_``.  The schemas live in their own group so that they
    do not show up among a kind's choices.
    """
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    for kind in KINDS:
        for name, pi in _kind(kind).items():
            cs.store(group=f"schema/{kind}", name=name, node=pi.params)
        for old, name in _ALIASES[kind].items():  # a config file still naming the old schema
            cs.store(group=f"schema/{kind}", name=old, node=_REGISTRY[kind][name].params)
