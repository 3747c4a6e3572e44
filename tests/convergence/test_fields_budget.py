"""The water budget recomputed from ``fields.nc`` alone (docs/outputs.md#fields): in a closed box
with no water surface (walls all round, ``scene.terms.emitter=false``) no water enters or
leaves, so sum(vapor + steam) h^3 of every snapshot must equal that of the first, to round-off.
The box starts (``scene.initial``) with a warm, moist Gaussian blob, supersaturated at its core,
so droplets condense, fall under a strong gravity onto the floor (a wall for droplets when there
is no water) and evaporate where the blob has mixed out.  The saved ``steam`` is checked against
an independent deposit (numpy) of the droplets that the checkpoint of the same step holds, and
the run's own diagnostics are checked to be the same whether snapshots are written or not
(saving deposits into a scratch array, never into state.steam)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from steamlab.core.build import build_run
from steamlab.core.config import ConfigError
from steamlab.core.grid import MacGrid
from steamlab.core.loop import Simulation, run_simulation
from steamlab.core.state import Droplets
from steamlab.physics.droplets import DropletPhysics
from steamlab.records.checkpoint import load_checkpoint
from steamlab.records.outputs import DiagnosticsPlot

N, STEPS, EVERY = 10, 40, 5
# room air at T_a = 1, dry, with a blob of T + 0.5 and qv 0.6 at its peak (Gaussian, std 1.8 cells,
# low in the box): supersaturated at its core, qv = 0.6 > q_s(1.5) = 600 exp(-20 / (1.5 + 1.2)) = 0.37
BLOB = ["shape=blob", "profile=gaussian", "centre=[0.5,0.5,0.3]", "radius=0.18"]
BOX = [
    f"grid.shape=[{N},{N},{N}]",
    "grid.sides=wall",
    "grid.top=wall",
    "scene.terms.emitter=false",
    "scene.gravity=[0,0,-0.5]",  # strong: droplets reach the floor within the run
    *(f"scene.initial.T.{b}" for b in BLOB + ["amplitude=0.5"]),
    *(f"scene.initial.qv.{b}" for b in BLOB + ["amplitude=0.6"]),
    "run.progress=false",
    "render=none",
    f"run.steps={STEPS}",
    f"output.fields_every={EVERY}",
]
ROUND_OFF = 1e-12
CENTRES = ("z_c", "y_c", "x_c")


def _run(compose, tmp_path, name, *extra):
    """The box, run without the diagnostics plot (seconds of drawing, nothing tested here)."""
    out = tmp_path / name
    out.mkdir()
    sim = Simulation(build_run(compose(BOX + list(extra))), out)
    sim.outputs = [o for o in sim.outputs if not isinstance(o, DiagnosticsPlot)]
    sim.run()
    return out


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    from steamlab.api import compose

    tmp = tmp_path_factory.mktemp("box")
    out = _run(compose, tmp, "run", f"output.checkpoint_every={EVERY}")
    quiet = _run(compose, tmp, "quiet", "output.fields_every=0")  # snapshots only at the ends
    return out, quiet


def test_water_budget_from_fields_alone_closes(box):
    out, _ = box
    with xr.open_dataset(out / "fields.nc") as f:
        for name in ("temperature", "vapor", "steam", "pressure", "u", "v", "w"):
            assert f[name].dtype == np.float64, name  # run.precision=float64, fields_precision=run
        h3 = float(f.attrs["cell_size"]) ** 3
        vapour = f["vapor"].sum(CENTRES).values * h3
        steam = f["steam"].sum(CENTRES).values * h3
        steps = f["step"].values
    assert list(steps) == list(range(0, STEPS + 1, EVERY))
    W = vapour + steam
    err = np.abs(W - W[0]) / W[0]
    assert err.max() <= ROUND_OFF, err
    assert steam[0] == 0.0 and np.all(steam[1:] > 0.02 * W[0]), steam  # it condensed
    # not a box kept closed by standing still: the air moved and droplets evaporated
    with xr.open_dataset(out / "diagnostics.nc") as d:
        assert float(d["evaporated_mass"].sum()) > 0.0 and float(d["max_speed"].max()) > 0.01
        assert float(d["water_outflow"][-1]) == 0.0 and float(d["water_emitted"][-1]) == 0.0


def test_saved_steam_is_the_droplets_at_that_instant(box):
    """fields.nc's steam equals a numpy deposit of the droplets the checkpoint of the same step
    holds; some of those droplets rest in the bottom layer, on the floor, and none was removed."""
    out, _ = box
    on_floor = 0
    with xr.open_dataset(out / "fields.nc") as f:
        for it, step in enumerate(f["step"].values[1:], start=1):
            ck = load_checkpoint(out / "checkpoints" / f"step_{int(step):08d}.npz")
            d = ck["droplets"]
            i, j, k = (np.clip(np.floor(d[a]).astype(int), 0, N - 1) for a in "xyz")  # h = 1
            ref = np.zeros((N, N, N))
            np.add.at(ref, (k, j, i), d["m"])
            np.testing.assert_allclose(f["steam"].isel(time=it).values, ref, rtol=ROUND_OFF, atol=0.0)
            assert int(f["particle_count"][it]) == d["m"].size
            assert d["z"].min() >= 0.0
            on_floor = max(on_floor, int((d["z"] < 1.0).sum()))
    assert on_floor > 0


def test_saving_leaves_the_run_unchanged(box):
    """Snapshots every 5 steps or none between the ends: diagnostics.nc is the same bit for bit."""
    out, quiet = box
    with xr.open_dataset(out / "diagnostics.nc") as a, xr.open_dataset(quiet / "diagnostics.nc") as b:
        keep = [v for v in a.data_vars if not v.startswith("seconds_")]
        xr.testing.assert_identical(a[keep].drop_attrs(), b[keep].drop_attrs())
    with xr.open_dataset(out / "fields.nc") as a, xr.open_dataset(quiet / "fields.nc") as b:
        assert list(b["step"].values) == [0, STEPS]
        xr.testing.assert_identical(a.isel(time=[0, -1]).drop_attrs(), b.drop_attrs())


def test_float32_files_on_request_and_bad_value_refused(compose, tmp_path):
    cfg = compose(BOX + ["run.steps=0", "output.fields_precision=float32"])  # the step-0 snapshot only
    run_simulation(cfg, tmp_path / "f32")
    with xr.open_dataset(tmp_path / "f32" / "fields.nc") as f:
        assert f["steam"].dtype == np.float32 and f["u"].dtype == np.float32
    with pytest.raises(ConfigError, match=r"output.fields_precision='float16' .*run, float32"):
        build_run(compose(BOX + ["output.fields_precision=float16"]))


def test_wall_floor_reflects_droplets_and_keeps_them():
    """DropletPhysics(floor="wall"): a droplet moving below z = 0 is reflected (z -> -z) with its
    vertical velocity zeroed, as at the other walls; none counts as fallen into the water."""
    g = MacGrid(4, 4, 4, sides="wall", top="wall")
    d = Droplets(8)
    d.n = 3
    d.x[:3], d.y[:3], d.z[:3] = 1.5, 2.5, [0.2, 0.6, 3.0]
    d.vz[:3] = [-1.0, -0.4, -1.0]
    d.m[:3] = 0.5
    ph = DropletPhysics(g, d, alpha=1.0, S_a=1.0, S_b=1.0, S_s=1.0, Q=0.0, particle_mass=0.5, seed=0, floor="wall")
    st = ph.move(1.0)
    assert d.n == 3 and st.water_mass == 0.0 and st.water_count == 0
    np.testing.assert_allclose(d.z[:3], [0.8, 0.2, 2.0])
    np.testing.assert_array_equal(d.vz[:3], [0.0, -0.4, -1.0])
    with pytest.raises(ValueError, match="floor"):
        DropletPhysics(g, d, alpha=1.0, S_a=1.0, S_b=1.0, S_s=1.0, Q=0.0, particle_mass=0.5, seed=0, floor="sand")
