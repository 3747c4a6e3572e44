"""Imports every built-in plugin module so that each registers itself (entry point ``builtin``)."""

import importlib

MODULES = (
    "steamlab.advection.semi_lagrangian",
    "steamlab.advection.maccormack",
    "steamlab.advection.bfecc",
    "steamlab.advection.muscl",
    "steamlab.diffusion.explicit",
    "steamlab.diffusion.none",
    "steamlab.diffusion.implicit",
    "steamlab.pressure.iccg",
    "steamlab.pressure.fft",
    "steamlab.pressure.mic0",
    "steamlab.pressure.jacobi",
    "steamlab.pressure.sor",
    "steamlab.pressure.mgpcg",
    "steamlab.pressure.masked_mic0",
    "steamlab.pressure.masked_mgpcg",
    "steamlab.noise.perlin",
    "steamlab.noise.none",
    "steamlab.noise.fbm",
    "steamlab.noise.white",
    "steamlab.noise.animated",
    "steamlab.drag.exponential",
    "steamlab.drag.explicit",
    "steamlab.render.none",
    "steamlab.render.raycast",
    "steamlab.objective.reference",
    "steamlab.objective.targets",
)

for _m in MODULES:
    importlib.import_module(_m)
