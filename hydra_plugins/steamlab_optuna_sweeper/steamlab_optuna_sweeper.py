"""``hydra/sweeper=optuna``: a Hydra sweeper that searches with Optuna's ask-and-tell (docs/tuning.md#the-sweeper).

Optuna is imported only when a sweep starts: Hydra's plugin scan imports this module in
every Hydra app of the environment.
"""

from __future__ import annotations

import logging
import math
import numbers
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from hydra.core.utils import JobReturn
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)

SAMPLERS = ("tpe", "cmaes", "random")
DIRECTIONS = ("minimize", "maximize")
STUDY_FILE = "optuna.yaml"


@dataclass
class OptunaSweeperConf:
    _target_: str = "hydra_plugins.steamlab_optuna_sweeper.steamlab_optuna_sweeper.OptunaSweeper"
    sampler: str = "tpe"  # tpe | cmaes | random
    seed: int = 0  # each process seeds its sampler from (seed, the number of its first trial)
    direction: str = "minimize"  # minimize | maximize
    n_trials: int = 20  # the study's total, shared by every process on the same storage
    n_jobs: int = 1  # trials asked and launched together
    storage: Optional[str] = None  # null: hydra.sweep.dir/optuna.journal; a path: a journal file; a URL: an RDB
    study_name: str = "steamlab"
    heartbeat: int = 60  # seconds between an RDB storage's heartbeats of running trials (0: none)
    params: Dict[str, Any] = field(default_factory=dict)  # key -> sweep string; the command line wins


def store_config() -> None:
    ConfigStore.instance().store(
        group="hydra/sweeper", name="optuna", node=OptunaSweeperConf, provider="steamlab_optuna_sweeper"
    )


def register() -> None:
    """Register the sweeper with Hydra and store its config (idempotent), for installs Hydra's scan misses."""
    from hydra.core.plugins import Plugins

    Plugins.instance().register(OptunaSweeper)
    store_config()


def _write(path: Path, text: str) -> None:
    """Write ``text`` atomically: another sweeper on the same sweep directory may write it at the same time."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _objective(ret: JobReturn) -> tuple[float | None, str]:
    """The job's value if it is a finite number, else None and why."""
    try:
        value = ret.return_value
    except Exception as exc:
        return None, f"the job raised {type(exc).__name__}: {exc}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return None, f"the job returned {value!r}, not a number"
    if not math.isfinite(value):
        return None, f"the job returned {value!r}, not a finite number"
    return float(value), ""


def _consecutive(trials: list) -> list[list]:
    """``trials`` in runs of consecutive numbers: a launch numbers its jobs from one index on."""
    runs: list[list] = []
    for t in trials:
        if runs and t.number == runs[-1][-1].number + 1:
            runs[-1].append(t)
        else:
            runs.append([t])
    return runs


class OptunaSweeper(Sweeper):
    """Asks Optuna for trials, launches each batch through the configured launcher, tells it the jobs' values."""

    def __init__(
        self,
        sampler: str = "tpe",
        seed: int = 0,
        direction: str = "minimize",
        n_trials: int = 20,
        n_jobs: int = 1,
        storage: Optional[str] = None,
        study_name: str = "steamlab",
        heartbeat: int = 60,
        params: Optional[Dict[str, Any]] = None,
    ) -> None:
        self.sampler, self.seed, self.direction = sampler, seed, direction
        self.n_trials, self.n_jobs, self.storage, self.study_name = n_trials, n_jobs, storage, study_name
        self.heartbeat = heartbeat
        if isinstance(params, DictConfig):
            params = OmegaConf.to_container(params, resolve=True)
        self.params = dict(params or {})
        self.config: Optional[DictConfig] = None
        self.hydra_context: Optional[HydraContext] = None
        self.launcher = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        from hydra.core.plugins import Plugins

        self.config, self.hydra_context = config, hydra_context
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config
        )

    def check(self) -> None:
        """Refuse settings out of range, naming the key, the value and what is allowed."""
        from ._space import need

        k = "hydra.sweeper."
        need(self.sampler in SAMPLERS, k + "sampler", self.sampler, "one of " + ", ".join(SAMPLERS))
        need(self.direction in DIRECTIONS, k + "direction", self.direction, "one of " + ", ".join(DIRECTIONS))
        need(self.seed >= 0, k + "seed", self.seed, "an integer >= 0")
        need(self.n_trials >= 1, k + "n_trials", self.n_trials, "the study's total number of trials, >= 1")
        need(self.n_jobs >= 1, k + "n_jobs", self.n_jobs, "the trials launched together, >= 1")
        need(self.heartbeat >= 0, k + "heartbeat", self.heartbeat, "seconds between heartbeats, >= 0 (0: none)")
        need(bool(self.study_name), k + "study_name", self.study_name, "a non-empty name")
        need(
            self.storage is None or bool(self.storage),
            k + "storage",
            self.storage,
            "null (a journal file in hydra.sweep.dir), a journal file path, or a database URL",
        )
        if self.storage and "://" not in self.storage:
            need(not Path(self.storage).expanduser().is_dir(), k + "storage", self.storage, "a file, not a directory")

    def sweep(self, arguments: List[str]) -> Any:
        import optuna

        from . import _space, _study

        assert self.config is not None and self.launcher is not None
        self.check()
        space, fixed = _space.parse(self.params, arguments)
        _space.need(
            bool(space),
            "hydra.sweeper.params",
            self.params,
            "at least one searched override, e.g. 'x=interval(0,1)' on the command line",
        )
        self.validate_batch_is_legal([fixed + [p.override(p.example()) for p in space]])

        optuna.logging.disable_default_handler()  # Optuna's messages through Hydra's logging
        optuna.logging.enable_propagation()
        # ask-and-tell records the heartbeats itself (_study.Heartbeat)
        warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used with Study.optimize")
        sweep_dir = Path(self.config.hydra.sweep.dir).absolute()
        sweep_dir.mkdir(parents=True, exist_ok=True)
        _write(sweep_dir / "multirun.yaml", OmegaConf.to_yaml(self.config))
        where = _study.resolve_storage(self.storage, sweep_dir)
        storage = _study.open_storage(where, self.heartbeat)
        study = optuna.create_study(
            storage=storage,
            study_name=self.study_name,
            direction=self.direction,
            sampler=_study.make_sampler(self.sampler, self.seed),
            load_if_exists=True,
        )
        _space.need(
            study.direction.name.lower() == self.direction,
            "hydra.sweeper.direction",
            self.direction,
            f"the direction of the study {self.study_name!r} in {where.location}: {study.direction.name.lower()}",
        )
        self._write_study_file(sweep_dir, where, space, fixed)

        heartbeat = _study.Heartbeat(storage, self.heartbeat)
        try:
            returns = self._run(study, space, fixed, where, heartbeat)
        finally:
            heartbeat.close()
        self._report(study)
        return returns

    def _write_study_file(self, sweep_dir: Path, where, space, fixed) -> None:
        import yaml

        doc = {
            "storage": where.location,
            "storage_kind": where.kind,
            "study_name": self.study_name,
            "direction": self.direction,
            "sampler": self.sampler,
            "seed": self.seed,
            "n_trials": self.n_trials,
            "n_jobs": self.n_jobs,
            "space": {p.name: p.describe() for p in space},
            "fixed": fixed,
        }
        _write(sweep_dir / STUDY_FILE, yaml.safe_dump(doc, sort_keys=False))

    def _run(self, study, space, fixed, where, heartbeat) -> list:
        from optuna.trial import TrialState

        from . import _study

        me = _study.owner()
        seeded = False
        returns = []
        while True:
            with _study.ask_lock(where.lock_path):
                _study.fail_stale(study, exclusive=where.locked)
                budget = self.n_trials - _study.counted(study)
                if budget <= 0:
                    break
                batch = []
                for _ in range(min(self.n_jobs, budget)):
                    if not seeded:  # the next number, unless a WAITING trial is popped or (no lock) another asks
                        first = len(study.get_trials(deepcopy=False))
                        study.sampler = self._sampler(first)
                    trial = study.ask()
                    trial.set_user_attr(_study.OWNER, me)
                    heartbeat.add(trial)
                    batch.append(trial)
                    if not seeded and trial.number != first:
                        study.sampler = self._sampler(trial.number)
                    seeded = True
            pending = {t.number: t for t in batch}
            try:
                values = {t.number: {p.name: p.suggest(t) for p in space} for t in batch}
                for run in _consecutive(batch):
                    overrides = [fixed + [p.override(values[t.number][p.name]) for p in space] for t in run]
                    rets = self.launcher.launch(overrides, initial_job_idx=run[0].number)
                    returns.append(rets)
                    for t, ret in zip(run, rets):
                        self._tell(study, t, ret)
                        heartbeat.discard(t)
                        del pending[t.number]
            except BaseException:
                for t in pending.values():
                    study.tell(t, state=TrialState.FAIL, skip_if_finished=True)
                    log.warning("trial %d marked FAIL: the sweep stopped before its job returned", t.number)
                raise
        return returns

    def _sampler(self, first_trial: int):
        from . import _study

        seed = _study.process_seed(self.seed, first_trial)
        log.info("%s sampler seeded with %d (seed=%d, first trial %d)", self.sampler, seed, self.seed, first_trial)
        return _study.make_sampler(self.sampler, seed)

    def _tell(self, study, trial, ret: JobReturn) -> None:
        from optuna.trial import TrialState

        from . import _study

        try:
            trial.set_user_attr(_study.OUTPUT_DIR, str(ret.hydra_cfg.hydra.runtime.output_dir))
        except AttributeError:
            pass
        value, why = _objective(ret)
        if value is None:
            trial.set_user_attr(_study.FAILURE, why)
            study.tell(trial, state=TrialState.FAIL)
            log.warning("trial %d FAIL: %s", trial.number, why)
        else:
            study.tell(trial, value)
            log.info("trial %d: %r", trial.number, value)

    def _report(self, study) -> None:
        from optuna.trial import TrialState

        trials = study.get_trials(deepcopy=False)
        states = {s.name: sum(t.state == s for t in trials) for s in TrialState}
        log.info(
            "study %r: %d trials of n_trials=%d (%s)",
            self.study_name,
            len(trials),
            self.n_trials,
            ", ".join(f"{n} {k}" for k, n in states.items() if n),
        )
        if states["COMPLETE"]:
            best = study.best_trial
            log.info("best value %r at trial %d: %s", best.value, best.number, best.params)
        else:
            log.warning("no trial of study %r has completed", self.study_name)


def load_study(sweep_dir: str | os.PathLike):
    """The Optuna study of a sweep, from its ``optuna.yaml`` alone."""
    import optuna
    import yaml

    from . import _study

    doc = yaml.safe_load((Path(sweep_dir) / STUDY_FILE).read_text())
    where = _study.Storage(doc["storage_kind"], doc["storage"], None)
    return optuna.load_study(study_name=doc["study_name"], storage=_study.open_storage(where))


store_config()
