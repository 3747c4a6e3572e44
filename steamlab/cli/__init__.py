"""The console scripts: argument parsing and exit codes; the work is done elsewhere."""
