"""Peer comparisons: the smoke step in Taichi, Warp and PhiFlow and the Poisson solve in pyamg, beside
steamlab's own in one run.  Not part of the installed package: run from the repository root with the
``peers`` extra, ``pip install ".[peers]"`` then ``python -m benchmarks.peers`` (or ``steamlab-bench --peers``)."""
