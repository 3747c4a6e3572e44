"""steamlab: steam (vapour condensing into droplets above warm water) as a plugin-based experiment framework."""

import sys

__version__ = "0.1.0"

from steamlab.api import compose, open_run, plugins, run  # noqa: E402
from steamlab.core import registry  # noqa: E402

# third-party plugins import ``steamlab.registry`` (its home before steamlab.core existed)
sys.modules[__name__ + ".registry"] = registry

__all__ = ["compose", "run", "open_run", "plugins", "registry", "__version__"]
