"""The study's storage, who owns a running trial, and the lock around counting and asking.

A trial steamlab asks carries the user attribute ``steamlab.owner``: the sweeper process's
host name, boot id, pid namespace, pid and start time (the last three from ``/proc`` where
there is one).  A RUNNING trial's owner is dead when it ran on this host (same name, same
pid namespace) and that pid is gone, a zombie, or a later process; or when this host has
rebooted since.  An owner on another host cannot be seen: its trial counts as running,
unless an RDB storage's heartbeat has gone stale (Optuna's ``fail_stale_trials``).
"""

from __future__ import annotations

import contextlib
import inspect
import logging
import os
import socket
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import optuna
from optuna.trial import TrialState

try:
    import fcntl
except ImportError:  # not POSIX: no ask lock
    fcntl = None

log = logging.getLogger(__name__)

OWNER = "steamlab.owner"
FAILURE = "steamlab.failure"
OUTPUT_DIR = "steamlab.output_dir"
LOCK_SUFFIX = ".ask.lock"


@dataclass
class Storage:
    """Where the study lives: ``journal`` (a file path) or ``rdb`` (an SQLAlchemy URL), absolute."""

    kind: str
    location: str
    lock_path: Path | None  # the file locked around counting and asking; None: no lock (a database server)

    @property
    def locked(self) -> bool:
        """Whether ``ask_lock`` makes counting and asking exclusive between processes."""
        return self.lock_path is not None and fcntl is not None


def resolve_storage(storage: str | None, sweep_dir: Path) -> Storage:
    """``hydra.sweeper.storage`` as a Storage: null, a journal file path, or a URL (has ``://``)."""
    if "://" not in (storage or ""):
        path = (sweep_dir / "optuna.journal") if storage is None else Path(storage).expanduser()
        path = path.parent.resolve() / path.name  # one lock file for every spelling of the path
        return Storage("journal", str(path), Path(str(path) + LOCK_SUFFIX))
    from sqlalchemy.engine import make_url

    url = make_url(storage)
    if url.drivername.split("+")[0] != "sqlite":
        return Storage("rdb", storage, None)
    if not url.database or url.database == ":memory:":
        return Storage("rdb", storage, None)
    db = Path(url.database).expanduser()
    db = db.parent.resolve() / db.name
    absolute = url.set(database=str(db)).render_as_string(hide_password=False)
    return Storage("rdb", absolute, Path(str(db) + LOCK_SUFFIX))


def open_storage(s: Storage, heartbeat: int = 0) -> optuna.storages.BaseStorage:
    """The Optuna storage; an RDB one records heartbeats every ``heartbeat`` seconds (0: none)."""
    if s.kind == "journal":
        from optuna.storages.journal import JournalFileBackend, JournalStorage

        Path(s.location).parent.mkdir(parents=True, exist_ok=True)
        return JournalStorage(JournalFileBackend(s.location))
    kwargs = {}
    if s.location.startswith("sqlite"):
        if s.lock_path is not None:
            s.lock_path.parent.mkdir(parents=True, exist_ok=True)
        kwargs["engine_kwargs"] = {"connect_args": {"timeout": 60}}  # two sweepers write at once
    if heartbeat:
        kwargs.update(heartbeat_interval=heartbeat, grace_period=2 * heartbeat)
        callback = "heartbeat_stale_trial_callback"  # Optuna 4.9's name for failed_trial_callback
        if callback not in inspect.signature(optuna.storages.RDBStorage).parameters:
            callback = "failed_trial_callback"
        kwargs[callback] = _stale_heartbeat
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RDBStorage(s.location, **kwargs)


def _stale_heartbeat(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
    log.warning("trial %d: its heartbeat stopped; marked FAIL", trial.number)


def heartbeat_interval(storage: optuna.storages.BaseStorage) -> int | None:
    """The storage's heartbeat interval (RDB storages, and Optuna's cache around them), else None."""
    get = getattr(storage, "get_heartbeat_interval", None)
    return get() if get is not None else None


@contextlib.contextmanager
def ask_lock(path: Path | None):
    """An exclusive lock on ``path`` (released by the kernel when the process dies); none for None."""
    if path is None or fcntl is None:
        yield
        return
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _read(path: str) -> str | None:
    try:
        with open(path) as f:
            return f.read().strip()
    except OSError:
        return None


def _pid_namespace() -> str | None:
    try:
        return os.readlink("/proc/self/ns/pid")
    except OSError:
        return None


def _proc_stat(pid: int) -> tuple[str, int] | None:
    """A process's state letter and start time (clock ticks after boot), from /proc."""
    text = _read(f"/proc/{pid}/stat")
    if text is None:
        return None
    fields = text.rsplit(")", 1)[-1].split()
    return fields[0], int(fields[19])


def owner() -> dict:
    """This process, as ``steamlab.owner`` records it."""
    stat = _proc_stat(os.getpid())
    return {
        "host": socket.gethostname(),
        "boot": _read("/proc/sys/kernel/random/boot_id"),
        "pidns": _pid_namespace(),
        "pid": os.getpid(),
        "start": stat[1] if stat else None,
    }


def owner_alive(rec: dict | None) -> bool | None:
    """Whether the process that ``rec`` records is alive: True, False, or None (it cannot be seen from here)."""
    if not isinstance(rec, dict) or rec.get("host") != socket.gethostname():
        return None
    boot = _read("/proc/sys/kernel/random/boot_id")
    if rec.get("boot") and boot and rec["boot"] != boot:
        return False
    ns = _pid_namespace()
    if rec.get("pidns") and ns and rec["pidns"] != ns:
        return None
    pid = int(rec.get("pid", -1))
    if pid <= 0:
        return None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    if not os.path.exists("/proc/self/stat"):
        return True
    stat = _proc_stat(pid)
    if stat is None or stat[0] in "ZX":
        return False
    return rec.get("start") is None or stat[1] == rec["start"]


def fail_stale(study: optuna.Study, exclusive: bool) -> list[int]:
    """Mark FAIL the RUNNING trials whose owner is dead; the numbers failed.

    ``exclusive``: the caller holds the ask lock, so a RUNNING trial without an owner was
    asked by a process that died before recording itself, and is failed too.
    """
    if heartbeat_interval(study._storage):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            optuna.storages.fail_stale_trials(study)  # logged by _stale_heartbeat
    failed = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        rec = t.user_attrs.get(OWNER)
        alive = owner_alive(rec)
        if alive is False or (rec is None and exclusive):
            study.tell(t.number, state=TrialState.FAIL, skip_if_finished=True)
            why = f"its process {rec['pid']} on {rec['host']} is gone" if rec else "it records no owner"
            log.warning("trial %d was left RUNNING and %s; marked FAIL", t.number, why)
            failed.append(t.number)
    return failed


def counted(study: optuna.Study) -> int:
    """The trials that count towards n_trials: finished or running (after ``fail_stale``), not WAITING."""
    return sum(t.state != TrialState.WAITING for t in study.get_trials(deepcopy=False))


def process_seed(seed: int, first_trial: int) -> int:
    """The sampler seed of a process whose first trial is ``first_trial``: the storage never repeats a number."""
    return int(np.random.SeedSequence([seed, first_trial]).generate_state(1)[0])


def make_sampler(name: str, seed: int) -> optuna.samplers.BaseSampler:
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, constant_liar=True)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed)
    return optuna.samplers.RandomSampler(seed=seed)


class Heartbeat:
    """Records the heartbeat of this process's running trials every ``interval`` seconds (RDB storages)."""

    def __init__(self, storage: optuna.storages.BaseStorage, interval: int) -> None:
        on = bool(heartbeat_interval(storage))
        self.storage, self.interval = storage, interval
        self.ids: set[int] = set()
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="steamlab-heartbeat", daemon=True) if on else None
        if self.thread is not None:
            self.thread.start()

    def add(self, trial: optuna.Trial) -> None:
        if self.thread is not None:
            self.storage.record_heartbeat(trial._trial_id)
            with self.lock:
                self.ids.add(trial._trial_id)

    def discard(self, trial: optuna.Trial) -> None:
        with self.lock:
            self.ids.discard(trial._trial_id)

    def _run(self) -> None:
        while not self.stop.wait(self.interval):
            with self.lock:
                ids = sorted(self.ids)
            for trial_id in ids:
                try:
                    self.storage.record_heartbeat(trial_id)
                except Exception as exc:  # a lost connection: the next beat may get through
                    log.warning("heartbeat of trial id %d not recorded: %s", trial_id, exc)

    def close(self) -> None:
        if self.thread is not None:
            self.stop.set()
            self.thread.join()
