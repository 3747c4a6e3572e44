"""What a run writes: NetCDF diagnostics and fields, checkpoints, provenance, frames, VDB, plots."""
