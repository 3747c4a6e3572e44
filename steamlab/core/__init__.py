"""The run core: config schema, plugin registry, grid, state, the step, building and running a run."""
