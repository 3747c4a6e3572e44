"""A toy Hydra app for tests/e2e/test_optuna_sweeper.py: returns a known function of its config.

Each job writes ``result.json`` (its pid, job number, config and the config values' types)
into its output directory and returns ``(x - 1.3)^2 + (y + 0.7)^2``, or fails as
``outcomes`` says for its job number.
"""

import json
import math
import os
import time
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

from hydra_plugins.steamlab_optuna_sweeper import register

register()

MINIMUM = (1.3, -0.7)
FAILURES = {"nan": math.nan, "inf": math.inf, "none": None, "text": "not a number"}


def _rendezvous(folder: Path, peers: int, timeout: float = 60.0) -> None:
    """Wait until ``peers`` processes have run a job (so that each holds a trial)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / str(os.getpid())).touch()
    end = time.monotonic() + timeout
    while len(list(folder.iterdir())) < peers and time.monotonic() < end:
        time.sleep(0.02)


@hydra.main(version_base=None, config_path="conf", config_name="config")
def main(cfg):
    hc = HydraConfig.get()
    num, out = int(hc.job.num), Path(hc.runtime.output_dir)
    if cfg.block_at == num:
        (out / "blocked").write_text(str(os.getpid()))
        time.sleep(600)
    if cfg.rendezvous:
        _rendezvous(Path(cfg.rendezvous), cfg.peers)
    time.sleep(cfg.sleep)
    values = OmegaConf.to_container(cfg)
    outcome = cfg.outcomes[num % len(cfg.outcomes)] if cfg.outcomes else "ok"
    value = (cfg.x - MINIMUM[0]) ** 2 + (cfg.y - MINIMUM[1]) ** 2
    record = {"pid": os.getpid(), "num": num, "cfg": values, "types": {k: type(v).__name__ for k, v in values.items()}}
    (out / "result.json").write_text(json.dumps(dict(record, outcome=outcome, value=value)))
    if outcome == "raise":
        raise RuntimeError(f"job {num} fails on purpose")
    return FAILURES[outcome] if outcome in FAILURES else value


if __name__ == "__main__":
    main()
