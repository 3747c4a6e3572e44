"""steamlab's studies, ``experiments/NAME.yaml``, as the Hydra config group ``experiment``.

A search-path root's sub-folders are its config groups, so ``experiments/`` appended
as a plain ``file://`` (or ``pkg://``) root would hold primary configs, not the group
``experiment``, and ``+experiment=NAME`` would stay a silent plain key.
``ExperimentsConfigSource`` (scheme ``steamlab-experiments``) therefore wraps one
ordinary source and serves its YAML files under the group name ``experiment``.
``SteamlabSearchPathPlugin`` appends it, for steamlab's own app only, pointing at
the absolute folder of the package ``steamlab.experiments`` when that is importable
(the wheel, and editable installs mapping it to ``experiments/``), else at
``<repo>/experiments`` beside the ``steamlab`` package.

Third-party plugins' configs: every entry point of the group ``steamlab.conf``
(``steamlab.core.registry.config_search_paths``) names a package, or a search-path string,
whose ``<kind>/<name>.yaml`` files join steamlab's config groups.  The plugin appends
each after steamlab's own ``conf/`` (so a built-in config of the same name wins), with
the provider ``steamlab.conf:<entry point name>``.  A package declares, beside the
``steamlab.plugins`` entry point that registers its classes::

    [project.entry-points."steamlab.conf"]
    my_pkg = "my_pkg.conf"      # my_pkg/conf/advection/my_scheme.yaml -> advection=my_scheme

Hydra finds these classes by scanning the ``hydra_plugins`` namespace, which works for
wheels but not for setuptools' default (PEP 660) editable installs; ``register()``
registers them explicitly and is safe to call in addition to the scan.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import List, Optional

from hydra.core.config_search_path import ConfigSearchPath
from hydra.core.object_type import ObjectType
from hydra.plugins.config_source import ConfigLoadError, ConfigResult, ConfigSource
from hydra.plugins.search_path_plugin import SearchPathPlugin

GROUP = "experiment"
SCHEME = "steamlab-experiments"
APP_CONFIG = "pkg://steamlab.conf"


def experiments_location() -> str | None:
    """The inner search-path string of the studies folder, or None when steamlab is absent."""
    try:
        spec = importlib.util.find_spec("steamlab.experiments")
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.submodule_search_locations:
        folder = Path(list(spec.submodule_search_locations)[0])
        if folder.is_dir():
            return f"file://{folder.resolve()}"
        return "pkg://steamlab.experiments"  # e.g. a zipped install
    try:
        spec = importlib.util.find_spec("steamlab")
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(list(spec.submodule_search_locations)[0]).resolve().parent / "experiments"
    return f"file://{folder}"


class ExperimentsConfigSource(ConfigSource):
    """The configs of an inner source (``file://...`` or ``pkg://...``) as the group ``experiment``."""

    def __init__(self, provider: str, path: str) -> None:
        super().__init__(provider=provider, path=path)
        from hydra._internal.sources_registry import SourcesRegistry

        inner_type = SourcesRegistry.instance().resolve(self.path.split("://", 1)[0] if "://" in self.path else "file")
        self.inner = inner_type(provider, self.path)

    @staticmethod
    def scheme() -> str:
        return SCHEME

    @staticmethod
    def _sub(config_path: str) -> Optional[str]:
        """The inner path of ``experiment[/...]``; None for anything outside the group."""
        path = config_path.strip("/")
        if path == GROUP:
            return ""
        if path.startswith(GROUP + "/"):
            return path[len(GROUP) + 1 :]
        return None

    def load_config(self, config_path: str) -> ConfigResult:
        sub = self._sub(config_path)
        if not sub:
            raise ConfigLoadError(f"Config not found : {config_path}")
        return self.inner.load_config(sub)

    def available(self) -> bool:
        return self.inner.available()

    def is_group(self, config_path: str) -> bool:
        if config_path.strip("/") == "":
            return True
        sub = self._sub(config_path)
        return sub is not None and self.inner.available() and self.inner.is_group(sub)

    def is_config(self, config_path: str) -> bool:
        sub = self._sub(config_path)
        return bool(sub) and self.inner.available() and self.inner.is_config(sub)

    def list(self, config_path: str, results_filter: Optional[ObjectType]) -> List[str]:
        if config_path.strip("/") == "":
            return [GROUP] if results_filter in (None, ObjectType.GROUP) and self.available() else []
        sub = self._sub(config_path)
        if sub is None or not self.is_group(config_path):
            return []
        return self.inner.list(sub, results_filter)


class SteamlabSearchPathPlugin(SearchPathPlugin):
    """Appends the studies folder to the search path of the app whose primary config is steamlab's."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        paths = [e.path or "" for e in search_path.get_path()]
        if APP_CONFIG not in paths:
            return
        if not any(p.startswith(SCHEME + "://") for p in paths):
            location = experiments_location()
            if location is not None:
                search_path.append(provider="steamlab-experiments", path=f"{SCHEME}://{location}")
        for provider, path in plugin_config_paths():
            if path not in paths:
                search_path.append(provider=provider, path=path)
                paths.append(path)


def plugin_config_paths() -> list[tuple[str, str]]:
    """``(provider, path)`` of the third-party config folders (entry points ``steamlab.conf``)."""
    try:
        from steamlab.core.registry import config_search_paths
    except ImportError:
        return []
    return config_search_paths()


def register() -> None:
    """Register both classes with Hydra by hand (idempotent), for installs its scan misses."""
    from hydra.core.plugins import Plugins

    plugins = Plugins.instance()
    plugins.register(ExperimentsConfigSource)
    plugins.register(SteamlabSearchPathPlugin)
