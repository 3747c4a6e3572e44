"""Studies over many runs: collecting sweeps, the Table 3.1 claims, onset, stability, speed
against error, and the Rayleigh-Benard validation."""


def __getattr__(name):
    # experiment files name the callback ``steamlab.studies.ReferenceRun`` (its old home)
    if name == "ReferenceRun":
        from steamlab.studies.claims import ReferenceRun

        return ReferenceRun
    raise AttributeError(f"module 'steamlab.studies' has no attribute {name!r}")
