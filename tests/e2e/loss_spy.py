"""A Hydra callback for the tests: appends each job's return value (what a sweeper reads) to ``returns.jsonl``
in the sweep directory."""

import json
from pathlib import Path

from hydra.experimental.callback import Callback


class ReturnSpy(Callback):
    def on_job_end(self, config, job_return, **kwargs) -> None:
        path = Path(config.hydra.sweep.dir) / "returns.jsonl"
        with path.open("a") as f:
            f.write(json.dumps({"num": config.hydra.job.num, "value": job_return.return_value}) + "\n")
