"""Numba kernels shared by several plugins, and the one jit wrapper (:func:`jit`)."""

from steamlab.kernels.jit import jit

__all__ = ["jit"]
