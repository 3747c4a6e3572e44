"""steamlab: steam (vapour condensing into droplets above warm water) as a plugin-based experiment framework."""
__version__ = "0.1.0"

from .api import compose, open_run, plugins, run  # noqa: E402

__all__ = ["compose", "run", "open_run", "plugins", "__version__"]
