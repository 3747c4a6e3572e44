"""Numba kernels shared by several plugins, and the one jit wrapper (:func:`jit`)."""
from .jit import jit

__all__ = ["jit"]
