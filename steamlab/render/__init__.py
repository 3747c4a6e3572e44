"""Renderers (kind ``render``): ``render=raycast`` (single-scattering volume ray casting of the
steam, the solids drawn opaque) and ``render=none`` (no frames).

Interface (:class:`steamlab.core.protocols.Renderer`)::

    class Renderer:
        enabled: bool   # False: the run writes no frames (render=none)
        def __init__(self, params, grid=None, scene_extinction=4.0, solid=None, **context): ...
        def render(self, grid, steam, droplets=None) -> np.ndarray | None
            # the frame, (height, width, 3) uint8, of the cell-centred steam density (the
            # droplets drawn instead when the renderer upsamples); an internal buffer that
            # the next call overwrites

The run passes the scene's extinction and the solids' cell mask (``solid``); frames are
written every ``output.frames_every`` steps, and ``steamlab-render`` draws saved fields again.
"""
