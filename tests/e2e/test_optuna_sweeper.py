"""hydra/sweeper=optuna as a user runs it: the toy app of tests/e2e/optuna_app, and steamlab once, as
subprocesses; the search-space mapping and the owner check also in process."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
import yaml
from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution
from optuna.trial import TrialState

from hydra_plugins.steamlab_optuna_sweeper import load_study
from hydra_plugins.steamlab_optuna_sweeper._space import SweeperConfigError, parse
from hydra_plugins.steamlab_optuna_sweeper._study import OWNER, owner, owner_alive

APP = Path(__file__).parent / "optuna_app" / "app.py"
XY = ["x=interval(-4,4)", "y=interval(-4,4)"]
MINIMUM = (1.3, -0.7)  # the toy app's


def _cmd(sweep: Path, *args: str) -> list[str]:
    return [sys.executable, str(APP), "-m", "hydra/sweeper=optuna", f"hydra.sweep.dir={sweep}", *args]


def sweep(cwd: Path, sweep_dir: Path, *args: str) -> subprocess.CompletedProcess:
    """The sweep's run; its ``stdout`` holds stderr too (Hydra logs to stdout, errors go to stderr)."""
    return subprocess.run(
        _cmd(sweep_dir, *args), cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=180
    )


def start(cwd: Path, sweep_dir: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        _cmd(sweep_dir, *args), cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def results(sweep_dir: Path) -> dict[int, dict]:
    """Job number -> the toy app's result.json."""
    return {
        int(d.name): json.loads((d / "result.json").read_text())
        for d in sweep_dir.iterdir()
        if d.name.isdigit() and (d / "result.json").exists()
    }


def trials(sweep_dir: Path) -> list[optuna.trial.FrozenTrial]:
    return load_study(sweep_dir).get_trials()


def test_tpe_finds_the_minimum(tmp_path):
    """30 TPE trials come within 0.4 of the quadratic's minimiser; trial N ran in job directory N."""
    d = tmp_path / "sweep"
    r = sweep(tmp_path, d, *XY, "hydra.sweeper.n_trials=30", "hydra.sweeper.seed=1")
    assert r.returncode == 0, r.stdout[-3000:]
    ts = trials(d)
    assert [t.number for t in ts] == list(range(30))
    assert all(t.state == TrialState.COMPLETE for t in ts)
    best = min(ts, key=lambda t: t.value)
    assert abs(best.params["x"] - MINIMUM[0]) < 0.4 and abs(best.params["y"] - MINIMUM[1]) < 0.4, best.params
    assert f"best value {best.value!r} at trial {best.number}" in r.stdout
    jobs = results(d)
    for t in ts:
        assert jobs[t.number]["cfg"]["x"] == t.params["x"] and jobs[t.number]["cfg"]["y"] == t.params["y"]
        assert math.isclose(t.value, jobs[t.number]["value"])
        assert t.user_attrs["steamlab.output_dir"] == str(d / str(t.number))
    doc = yaml.safe_load((d / "optuna.yaml").read_text())
    assert doc["storage"] == str(d / "optuna.journal") and doc["storage_kind"] == "journal"
    assert (doc["study_name"], doc["direction"], doc["sampler"], doc["seed"], doc["n_trials"]) == (
        "steamlab",
        "minimize",
        "tpe",
        1,
        30,
    )
    assert doc["space"]["x"] == {"sweep": "interval(-4,4)", "type": "float", "low": -4.0, "high": 4.0, "log": False,
                                 "step": None}  # fmt: skip


def test_spaces_give_values_of_the_right_type(tmp_path):
    """log, int, range (end excluded), choice (here from hydra.sweeper.params) and a plain comma list reach the job
    as the right type, in range."""
    d = tmp_path / "sweep"
    space = [
        "lr=tag(log,interval(1e-4,1e-1))",
        "n=int(interval(2,6))",
        "r=range(0,10,3)",
        "rf=range(0.0,1.0,0.25)",
        "+hydra.sweeper.params.c='choice(a,b,c)'",
        "s=1,2,3",
        "li=choice([1,2],[3,4])",
    ]
    r = sweep(tmp_path, d, *space, "hydra.sweeper.n_trials=10", "hydra.sweeper.sampler=random")
    assert r.returncode == 0, r.stdout[-3000:]
    jobs = results(d)
    assert sorted(jobs) == list(range(10))
    for job in jobs.values():
        cfg, types = job["cfg"], job["types"]
        assert types["lr"] == "float" and 1e-4 <= cfg["lr"] <= 1e-1
        assert types["n"] == "int" and 2 <= cfg["n"] <= 6
        assert types["r"] == "int" and cfg["r"] in (0, 3, 6, 9)
        assert types["rf"] == "float" and cfg["rf"] in (0.0, 0.25, 0.5, 0.75)
        assert cfg["c"] in ("a", "b", "c") and types["s"] == "int" and cfg["s"] in (1, 2, 3)
        assert cfg["li"] in ([1, 2], [3, 4])
    t = trials(d)[0]
    assert t.distributions["lr"] == FloatDistribution(1e-4, 1e-1, log=True)
    assert t.distributions["n"] == IntDistribution(2, 6)
    assert t.distributions["r"] == IntDistribution(0, 9, step=3)
    assert t.distributions["rf"] == FloatDistribution(0.0, 0.75, step=0.25)
    assert t.distributions["li"] == CategoricalDistribution(["[1,2]", "[3,4]"])
    assert jobs[0]["cfg"]["li"] == json.loads(t.params["li"])


def test_failing_jobs_are_fail_trials_and_the_study_goes_on(tmp_path):
    """A job that raises, or returns NaN, inf, None or text, is a FAIL trial with its reason; the rest complete
    (batches of two under the joblib launcher)."""
    d = tmp_path / "sweep"
    outcomes = ["ok", "raise", "nan", "none", "inf", "text"]
    r = sweep(
        tmp_path,
        d,
        *XY,
        "hydra.sweeper.n_trials=8",
        "hydra.sweeper.sampler=random",
        "hydra.sweeper.n_jobs=2",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        "outcomes=[" + ",".join(f"'{o}'" for o in outcomes) + "]",
    )
    assert r.returncode == 0, r.stdout[-3000:]
    ts = trials(d)
    assert len(ts) == 8
    why = {"raise": "raised RuntimeError", "nan": "nan", "none": "None", "inf": "inf", "text": "not a number"}
    for t in ts:
        outcome = outcomes[t.number % len(outcomes)]
        if outcome == "ok":
            assert t.state == TrialState.COMPLETE and t.value is not None
        else:
            assert t.state == TrialState.FAIL, (t.number, outcome)
            assert why[outcome] in t.user_attrs["steamlab.failure"]
            assert f"trial {t.number} FAIL" in r.stdout


def test_two_processes_share_one_study(tmp_path):
    """Two sweepers on one journal: one study, both processes' trials, n_trials in all, no number or point twice."""
    d = tmp_path / "sweep"
    args = (*XY, "hydra.sweeper.n_trials=12", "sleep=0.05", f"rendezvous={tmp_path / 'peers'}")
    procs = [start(tmp_path, d, *args) for _ in range(2)]
    outs = [p.communicate(timeout=180) for p in procs]
    for p, (err, _) in zip(procs, outs):
        assert p.returncode == 0, err[-3000:]
    ts = trials(d)
    assert sorted(t.number for t in ts) == list(range(12))
    assert all(t.state == TrialState.COMPLETE for t in ts)
    owners = {t.user_attrs[OWNER]["pid"] for t in ts}
    assert owners == {p.pid for p in procs}
    jobs = results(d)
    for t in ts:
        assert jobs[t.number]["pid"] == t.user_attrs[OWNER]["pid"]
        assert jobs[t.number]["cfg"]["x"] == t.params["x"]
    points = {(t.params["x"], t.params["y"]) for t in ts}
    assert len(points) == 12
    seeds = {
        line.split("seeded with ")[1].split()[0] for err, _ in outs for line in err.splitlines() if "seeded" in line
    }
    assert len(seeds) == 2


def test_killed_study_resumes_with_the_remaining_trials(tmp_path):
    """SIGKILL in trial 4 of a batch of two: the restart keeps trials 0-3, fails 4 and 5, and runs 6-9."""
    d = tmp_path / "sweep"
    args = (*XY, "hydra.sweeper.n_trials=10", "hydra.sweeper.n_jobs=2")
    p = start(tmp_path, d, *args, "block_at=4")
    end = time.monotonic() + 120
    while not (d / "4" / "blocked").exists():
        assert p.poll() is None and time.monotonic() < end, p.communicate()[0][-3000:] if p.poll() is not None else ""
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.communicate()
    before = {t.number: t for t in trials(d)}
    assert {n: t.state for n, t in before.items()} == {
        **{n: TrialState.COMPLETE for n in range(4)},
        4: TrialState.RUNNING,
        5: TrialState.RUNNING,
    }
    r = sweep(tmp_path, d, *args)
    assert r.returncode == 0, r.stdout[-3000:]
    after = {t.number: t for t in trials(d)}
    assert sorted(after) == list(range(10))
    for n in range(4):
        assert (after[n].state, after[n].value, after[n].params) == (
            TrialState.COMPLETE,
            before[n].value,
            before[n].params,
        )
    assert after[4].state == after[5].state == TrialState.FAIL
    assert "trial 4 was left RUNNING" in r.stdout and "trial 5 was left RUNNING" in r.stdout
    again = [after[n] for n in range(6, 10)]
    assert all(t.state == TrialState.COMPLETE for t in again)
    assert {t.user_attrs[OWNER]["pid"] for t in again} != {p.pid}
    assert {results(d)[n]["pid"] for n in range(6, 10)} == {t.user_attrs[OWNER]["pid"] for t in again}


BAD = [
    (["hydra.sweeper.sampler=grid"], "hydra.sweeper.sampler='grid' is not allowed: one of tpe, cmaes, random"),
    (["hydra.sweeper.direction=up"], "hydra.sweeper.direction='up' is not allowed: one of minimize, maximize"),
    (["hydra.sweeper.n_trials=0"], "hydra.sweeper.n_trials=0 is not allowed: the study's total number of trials"),
    (["hydra.sweeper.n_jobs=0"], "hydra.sweeper.n_jobs=0 is not allowed"),
    (["lr=interval(0.5,0.5)"], "lr='interval(0.5,0.5)' is not allowed: interval(low,high) with low < high"),
    (["lr=tag(log,interval(0,1))"], "lr='tag(log,interval(0,1))' is not allowed: a log interval needs low > 0"),
    (["r=range(3,3)"], "r='range(3,3)' is not allowed: a range that holds a value (Hydra's range excludes stop)"),
    (["+hydra.sweeper.params.lr='interval(2,1)'"], "hydra.sweeper.params.lr='interval(2,1)' is not allowed"),
    (["nokey=interval(0,1)"], "Could not override 'nokey'"),
    (["y=0.5"], "hydra.sweeper.params={} is not allowed: at least one searched override"),
]


def test_bad_config_is_refused_before_any_trial(tmp_path):
    """Each bad setting or space stops the sweep with its key, value and what is allowed; no job runs."""
    procs = []
    for i, (args, _) in enumerate(BAD):
        extra = () if any(a.startswith(("lr=", "r=", "nokey=", "y=", "+hydra")) for a in args) else XY
        procs.append(start(tmp_path, tmp_path / f"sweep{i}", *extra, *args))
    for i, ((args, message), p) in enumerate(zip(BAD, procs)):
        err, _ = p.communicate(timeout=120)
        assert p.returncode != 0, args
        assert message in err, (args, err[-2000:])
        assert not (tmp_path / f"sweep{i}").exists(), args


def test_direction_of_an_existing_study_is_kept(tmp_path):
    """Resuming a study with the other direction is refused, and runs nothing."""
    d = tmp_path / "sweep"
    assert sweep(tmp_path, d, *XY, "hydra.sweeper.n_trials=1").returncode == 0
    r = sweep(tmp_path, d, *XY, "hydra.sweeper.n_trials=3", "hydra.sweeper.direction=maximize")
    assert r.returncode != 0
    assert "hydra.sweeper.direction='maximize' is not allowed: the direction of the study 'steamlab'" in r.stdout
    assert len(trials(d)) == 1


def test_cmaes_sampler(tmp_path):
    """sampler=cmaes runs (its first trial random, then CMA-ES) and a maximising study keeps its direction."""
    d = tmp_path / "sweep"
    args = ("hydra.sweeper.n_trials=6", "hydra.sweeper.sampler=cmaes", "hydra.sweeper.direction=maximize")
    r = sweep(tmp_path, d, *XY, *args)
    assert r.returncode == 0, r.stdout[-3000:]
    study = load_study(d)
    assert study.direction.name == "MAXIMIZE"
    ts = study.get_trials()
    assert len(ts) == 6 and all(t.state == TrialState.COMPLETE for t in ts)
    assert len({(t.params["x"], t.params["y"]) for t in ts}) == 6
    assert study.best_value == max(t.value for t in ts)


def test_same_seed_same_sequence(tmp_path):
    """One process, one seed: the same 12 points twice (10 random start-up trials, then TPE); another seed differs."""

    def points(name, seed):
        r = sweep(tmp_path, tmp_path / name, *XY, "hydra.sweeper.n_trials=12", f"hydra.sweeper.seed={seed}")
        assert r.returncode == 0, r.stdout[-3000:]
        return [(t.params["x"], t.params["y"]) for t in trials(tmp_path / name)]

    first = points("a", 7)
    assert len(first) == 12
    assert points("b", 7) == first
    other = points("c", 8)
    assert not set(other) & set(first)


@pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning", "ignore:Heartbeat of storage")
def test_rdb_storage_heartbeat_and_foreign_owners(tmp_path):
    """sqlite: a foreign host's trial with a stale heartbeat is failed; one without a heartbeat counts as running."""
    db = tmp_path / "study.db"
    url = f"sqlite:///{db}"
    storage = optuna.storages.RDBStorage(url, heartbeat_interval=1, grace_period=2)
    study = optuna.create_study(storage=storage, study_name="steamlab")
    stale, foreign = study.ask(), study.ask()
    for t in (stale, foreign):
        t.set_user_attr(OWNER, {"host": "not-" + socket.gethostname(), "pid": 1})
    storage.record_heartbeat(stale._trial_id)
    time.sleep(2.5)
    d = tmp_path / "sweep"
    args = ("hydra.sweeper.n_trials=4", "hydra.sweeper.storage=sqlite:///study.db", "hydra.sweeper.heartbeat=1")
    r = sweep(tmp_path, d, *XY, *args)
    assert r.returncode == 0, r.stdout[-3000:]
    states = [t.state for t in optuna.load_study(study_name="steamlab", storage=url).get_trials()]
    assert states == [TrialState.FAIL, TrialState.RUNNING, TrialState.COMPLETE, TrialState.COMPLETE]
    assert "trial 0: its heartbeat stopped; marked FAIL" in r.stdout
    assert yaml.safe_load((d / "optuna.yaml").read_text())["storage"] == url


def test_steamlab_launches_two_jobs(tmp_path):
    """The real app: two jobs in hydra.sweep.dir/0 and /1, and optuna.yaml (trials FAIL while main returns None)."""
    d = tmp_path / "multirun"
    cmd = [sys.executable, "-c", "from steamlab.cli.run import main; main()", "-m", "hydra/sweeper=optuna"]
    args = ["hydra.sweeper.n_trials=2", "grid.shape=[8,8,8]", "run.steps=3", "render=none", "run.progress=false"]
    env = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
    r = subprocess.run(
        cmd + args + ["scene.k_b=interval(0.5,3.0)", f"hydra.sweep.dir={d}"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=600,
        env=env,
    )
    assert r.returncode == 0, r.stdout[-3000:]
    assert (d / "0" / "result.json").exists() and (d / "1" / "result.json").exists()
    doc = yaml.safe_load((d / "optuna.yaml").read_text())
    assert doc["n_trials"] == 2 and doc["space"]["scene.k_b"]["type"] == "float"
    ts = load_study(d).get_trials()
    assert [t.number for t in ts] == [0, 1]
    assert all(t.state in (TrialState.COMPLETE, TrialState.FAIL) for t in ts)
    assert all(0.5 <= t.params["scene.k_b"] <= 3.0 for t in ts)


def test_space_mapping():
    """Hydra's range end is excluded; the command line wins over hydra.sweeper.params; plain values stay fixed."""
    space, fixed = parse(
        {"a": "interval(0,1)", "b": 3, "scene": {"k_b": "choice(1.0,2.0)"}},
        ["a=range(10,0,-4)", "+q=hi", "f=range(0.0,1.0,0.3)", "g=tag(log,int(interval(1,64)))"],
    )
    dists = {p.name: p.distribution for p in space}
    assert dists == {
        "a": IntDistribution(2, 10, step=4),
        "scene.k_b": CategoricalDistribution([1.0, 2.0]),
        "f": FloatDistribution(0.0, 0.9, step=0.3),
        "g": IntDistribution(1, 64, log=True),
    }
    assert fixed == ["b=3", "+q=hi"]
    by_name = {p.name: p for p in space}
    assert by_name["scene.k_b"].override(2.0) == "scene.k_b=2.0" and by_name["f"].override(0.3) == "f=0.3"
    for bad in (
        "x=tag(log,int(interval(0,4)))",
        "x=choice(1,1)",
        "x=glob(*)",
        "x=range(0,5,0)",
        "x=tag(foo,choice(1,2))",
    ):
        with pytest.raises(SweeperConfigError, match="x="):
            parse({}, [bad])


def test_owner_alive():
    """A live process is alive, a reaped one dead, a later process of the same pid dead, another host unknown."""
    me = owner()
    assert owner_alive(me) is True
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    assert owner_alive(dict(me, pid=child.pid, start=None)) is False
    if me["start"] is not None:
        assert owner_alive(dict(me, start=me["start"] - 1)) is False
    assert owner_alive(dict(me, host="not-" + me["host"])) is None
    assert owner_alive(None) is None
