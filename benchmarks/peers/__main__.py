"""``python -m benchmarks.peers [options]``: ``steamlab-bench --peers`` with the same options."""

import sys

from steamlab.cli.bench import main

main(["--peers", *sys.argv[1:]])
