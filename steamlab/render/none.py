"""``render=none``: no frames and no rendering cost (``render=raycast`` draws them)."""

from dataclasses import dataclass

from steamlab.core.registry import register


@dataclass
class NoRenderParams:
    name: str = "none"


@register("render", "none", NoRenderParams)
class NoRender:
    """Renders nothing and costs nothing."""

    enabled = False

    def __init__(self, params, **context):
        self.params = params

    def render(self, *args, **kwargs):
        return None
