"""steamlab: steam (vapour condensing into droplets above warm water) as a plugin-based experiment framework."""
__version__ = "0.1.0"
