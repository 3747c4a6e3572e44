"""Benchmarks: the step's timings by stage and size (``steamlab-bench``), and its bandwidth floor."""
