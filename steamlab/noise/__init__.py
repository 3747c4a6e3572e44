"""Emitter noise (kind ``noise``): a field n(x, y, t) normalised to [0, 1].

Interface (:class:`steamlab.core.protocols.Noise`)::

    class Noise:
        time_dependent: bool   # optional (default False): the emitter samples again each step only then
        def __init__(self, params, seed=0, **context): ...
        def sample(self, x, y, t, out) -> None   # x, y: 2-D arrays of positions (grid units)

``noise=none`` gives its mean, 0.5 everywhere (docs/model.md#bottom-noise).
"""
