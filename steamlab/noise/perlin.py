"""Ken Perlin's improved noise (2002) as the emitter noise: ``noise=perlin``.

``improved_noise`` follows the reference Java implementation exactly: the reference
permutation table, the fade 6t^5 - 15t^4 + 10t^3 and the 12 gradient directions picked
by ``hash & 15``.  Its value lies within about [-1, 1] and is 0 on the integer lattice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from steamlab.core.registry import register
from steamlab.kernels.jit import jit

_PERMUTATION = (
    151,
    160,
    137,
    91,
    90,
    15,
    131,
    13,
    201,
    95,
    96,
    53,
    194,
    233,
    7,
    225,
    140,
    36,
    103,
    30,
    69,
    142,
    8,
    99,
    37,
    240,
    21,
    10,
    23,
    190,
    6,
    148,
    247,
    120,
    234,
    75,
    0,
    26,
    197,
    62,
    94,
    252,
    219,
    203,
    117,
    35,
    11,
    32,
    57,
    177,
    33,
    88,
    237,
    149,
    56,
    87,
    174,
    20,
    125,
    136,
    171,
    168,
    68,
    175,
    74,
    165,
    71,
    134,
    139,
    48,
    27,
    166,
    77,
    146,
    158,
    231,
    83,
    111,
    229,
    122,
    60,
    211,
    133,
    230,
    220,
    105,
    92,
    41,
    55,
    46,
    245,
    40,
    244,
    102,
    143,
    54,
    65,
    25,
    63,
    161,
    1,
    216,
    80,
    73,
    209,
    76,
    132,
    187,
    208,
    89,
    18,
    169,
    200,
    196,
    135,
    130,
    116,
    188,
    159,
    86,
    164,
    100,
    109,
    198,
    173,
    186,
    3,
    64,
    52,
    217,
    226,
    250,
    124,
    123,
    5,
    202,
    38,
    147,
    118,
    126,
    255,
    82,
    85,
    212,
    207,
    206,
    59,
    227,
    47,
    16,
    58,
    17,
    182,
    189,
    28,
    42,
    223,
    183,
    170,
    213,
    119,
    248,
    152,
    2,
    44,
    154,
    163,
    70,
    221,
    153,
    101,
    155,
    167,
    43,
    172,
    9,
    129,
    22,
    39,
    253,
    19,
    98,
    108,
    110,
    79,
    113,
    224,
    232,
    178,
    185,
    112,
    104,
    218,
    246,
    97,
    228,
    251,
    34,
    242,
    193,
    238,
    210,
    144,
    12,
    191,
    179,
    162,
    241,
    81,
    51,
    145,
    235,
    249,
    14,
    239,
    107,
    49,
    192,
    214,
    31,
    181,
    199,
    106,
    157,
    184,
    84,
    204,
    176,
    115,
    121,
    50,
    45,
    127,
    4,
    150,
    254,
    138,
    236,
    205,
    93,
    222,
    114,
    67,
    29,
    24,
    72,
    243,
    141,
    128,
    195,
    78,
    66,
    215,
    61,
    156,
    180,
)
# p[256 + i] = p[i], so that p[p[X] + Y + 1] never needs a wrap.
_P = np.array(_PERMUTATION + _PERMUTATION, dtype=np.int64)

_MASK64 = (1 << 64) - 1


@dataclass
class PerlinParams:
    name: str = "perlin"
    scale: float = 8.0
    speed: float = 0.0


@jit
def _fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


@jit
def _lerp(t, a, b):
    return a + t * (b - a)


@jit
def _grad(hash_, x, y, z):
    h = hash_ & 15
    u = x if h < 8 else y
    if h < 4:
        v = y
    elif h == 12 or h == 14:
        v = x
    else:
        v = z
    return (u if (h & 1) == 0 else -u) + (v if (h & 2) == 0 else -v)


@jit
def improved_noise(x, y, z):
    """Perlin's improved noise at (x, y, z) (lattice units); period 256 in each coordinate."""
    p = _P
    fx = math.floor(x)
    fy = math.floor(y)
    fz = math.floor(z)
    X = int(fx) & 255
    Y = int(fy) & 255
    Z = int(fz) & 255
    x = x - fx
    y = y - fy
    z = z - fz
    u = _fade(x)
    v = _fade(y)
    w = _fade(z)
    A = p[X] + Y
    AA = p[A] + Z
    AB = p[A + 1] + Z
    B = p[X + 1] + Y
    BA = p[B] + Z
    BB = p[B + 1] + Z
    return _lerp(
        w,
        _lerp(
            v,
            _lerp(u, _grad(p[AA], x, y, z), _grad(p[BA], x - 1.0, y, z)),
            _lerp(u, _grad(p[AB], x, y - 1.0, z), _grad(p[BB], x - 1.0, y - 1.0, z)),
        ),
        _lerp(
            v,
            _lerp(u, _grad(p[AA + 1], x, y, z - 1.0), _grad(p[BA + 1], x - 1.0, y, z - 1.0)),
            _lerp(u, _grad(p[AB + 1], x, y - 1.0, z - 1.0), _grad(p[BB + 1], x - 1.0, y - 1.0, z - 1.0)),
        ),
    )


@jit(parallel=True)
def _sample_kernel(x, y, inv_scale, ox, oy, z, out):
    """out = clip((1 + noise(x / scale + ox, y / scale + oy, z)) / 2, 0, 1) over 2-D arrays."""
    nj, ni = out.shape
    for j in numba.prange(nj):
        for i in range(ni):
            n = 0.5 * (1.0 + improved_noise(x[j, i] * inv_scale + ox, y[j, i] * inv_scale + oy, z))
            out[j, i] = min(max(n, 0.0), 1.0)


def _splitmix64(state: int) -> tuple[int, int]:
    """One step of splitmix64: (new state, 64-bit output)."""
    state = (state + 0x9E3779B97F4A7C15) & _MASK64
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    return state, z ^ (z >> 31)


def seed_offsets(seed: int) -> tuple[float, float, float]:
    """Lattice offsets (ox, oy, oz) of a seed: an integer cell in [0, 256) plus a fraction in [0.25, 0.75).

    The fraction keeps the sampled plane off the lattice planes, where the noise degenerates.
    """
    state = int(seed) & _MASK64
    offsets = []
    for _ in range(3):
        state, r = _splitmix64(state)
        offsets.append(float(r & 255) + 0.25 + 0.5 * (r >> 11) / 2.0**53)
    return tuple(offsets)


@register("noise", "perlin", PerlinParams)
class Perlin:
    """Perlin improved noise n(x, y, t) = clip((1 + noise(x/scale + ox, y/scale + oy, oz + speed t)) / 2, 0, 1).

    ``scale`` is the feature size in grid length units (> 0); ``speed`` is the rate of the
    third lattice coordinate per unit time (0: a static pattern); (ox, oy, oz) come from the seed.
    """

    def __init__(self, params: PerlinParams, seed: int = 0, **context) -> None:
        if not (math.isfinite(params.scale) and params.scale > 0.0):
            raise ValueError(f"noise.scale must be a positive finite length, got {params.scale!r}")
        if not math.isfinite(params.speed):
            raise ValueError(f"noise.speed must be finite, got {params.speed!r}")
        self.params = params
        self.seed = int(seed)
        self.offsets = seed_offsets(self.seed)
        self.time_dependent = params.speed != 0.0  # the emitter re-samples only then

    def sample(self, x, y, t, out) -> None:
        """Write n in [0, 1] at the positions (x, y) (2-D arrays, grid length units) at time t into out."""
        if x.shape != out.shape or y.shape != out.shape or out.ndim != 2:
            raise ValueError(f"noise: x {x.shape}, y {y.shape} and out {out.shape} must be equal 2-D shapes")
        ox, oy, oz = self.offsets
        _sample_kernel(x, y, 1.0 / self.params.scale, ox, oy, oz + self.params.speed * float(t), out)
