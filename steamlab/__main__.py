"""``python -m steamlab [overrides]``: the same as the ``steamlab`` command."""

from steamlab.cli.run import main

main()
