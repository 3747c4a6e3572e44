"""``steamlab-export RUN_DIR --blend``: Blender builds the scene and renders it, and the picture is the run's steam.

The default run (``steamlab``: fig3_1 at 32^3, 600 steps, 13 frames at steps 0, 50, ..., 600;
``render=none``, which changes no field) is exported with ``--blend --camera ortho --render 5``;
the PNG of frame 5 (step 200, when the steam covers part of the x-z face), seen along +y, is
compared with the steam of fields.nc integrated along y, tau = m sum_y steam h, mapped onto the
pixels (the domain's x-z face centred, spanning 1/1.1 of the image; Blender interpolates the
voxels linearly, so tau is interpolated bilinearly, falling to 0 one cell beyond the last centre):

- the shipped scene (white steam lit by a sun on a grey world): the intersection over union of
  "pixel differs from the background by more than 3 of 255" and "tau > 0.05", and the
  correlation of the brightness excess with 1 - exp(-tau); the same image flipped upside down,
  transposed, or rendered with density 0, scores far lower;
- the same .blend, copied elsewhere and reopened, with the steam made black (absorbing only)
  and the sun off: then the image is B exp(-tau) over the background B, so -ln(I / B), pixel by
  pixel, is the optical depth itself, a check of the density multiplier and of the volume's
  placement to a fraction of a cell.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

BLENDER = shutil.which("blender")
needs_blender = pytest.mark.skipif(
    BLENDER is None or importlib.util.find_spec("xuvdb") is None,
    reason="Blender is not installed (Debian: apt-get install blender), or the VDB writer xuvdb (extra 'vdb') is not",
)

iio = pytest.importorskip("imageio.v3")
ndimage = pytest.importorskip("scipy.ndimage")

ENV = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
N = 32  # cells per side: the default grid
RES = 120  # pixels per side of the orthographic render
MARGIN = 0.1  # the default free fraction around the domain
FRAME = 5  # Blender frame 5 = steam_0005.vdb = the frame at step 200
FRAMES = 13  # the default run saves its fields every 50 of 600 steps
DELTA = 3.0  # grey levels (of 255) for "differs from the background"
TAU0 = 0.05  # optical depth for "there is steam in the column"


def _cli(module, func, *args, cwd=None, timeout=600):
    exe = [sys.executable, "-c", f"from steamlab.cli.{module} import {func}; {func}()"]
    return subprocess.run(exe + list(args), capture_output=True, text=True, env=ENV, timeout=timeout, cwd=cwd)


def _blender(blend, code, timeout=300):
    r = subprocess.run(
        [BLENDER, "-b", str(blend), "--python-exit-code", "3", "--python-expr", code],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    return r.stdout


def _grey(path):
    """The image as grey levels 0..255 (the mean of R, G and B)."""
    return iio.imread(path)[..., :3].astype(np.float64).mean(axis=-1)


def _linear(grey):
    """sRGB grey levels (the Standard view transform) to linear radiance."""
    v = grey / 255.0
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The run, its ortho scene with frame FRAME rendered, and the same scene with density 0."""
    d = tmp_path_factory.mktemp("blender")
    run = d / "run"
    r = _cli(
        "run",
        "main",
        "render=none",
        "run.progress=false",
        f"output.dir={run}",
        cwd=d,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    common = ["--camera", "ortho", "--resolution", f"{RES}x{RES}", "--samples", "16", "--render", str(FRAME)]
    r = _cli("export", "export_main", str(run), "--blend", *common)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert f"{FRAMES} VDB files" in r.stdout and f"steam.blend: {FRAMES} frames" in r.stdout, r.stdout
    empty = run / "blender" / "empty.blend"
    r = _cli("export", "export_main", str(run), "--blend", *common, "--density", "0", "--out", str(empty))
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    return run


@pytest.fixture(scope="module")
def tau(built):
    """The optical depth along y of frame FRAME at each pixel centre of the orthographic image, (row, column)."""
    scene = json.loads((built / "blender" / "steam.json").read_text())
    with xr.open_dataset(built / "fields.nc") as ds:
        it = int(np.flatnonzero(ds["step"].values == scene["steps"][FRAME - 1])[0])
        h = float(ds.attrs["cell_size"])
        col = ds["steam"].isel(time=it).values.sum(axis=1) * h  # (z, x)
        cmax = max(float(ds["steam"].isel(time=k).sum("y_c").max()) * h for k in range(ds.sizes["time"]))
        x0, z0 = float(ds["x_c"][0]), float(ds["z_c"][0])
    # the rule of docs/outputs.md#blender: the densest y column of all frames has optical depth 3
    assert scene["density_multiplier"] == pytest.approx(3.0 / cmax, rel=1e-9)
    assert float(col.max()) > 0.3 * cmax, "little steam at step 200"
    assert 0.2 < float((col > 0.02 * cmax).mean()) < 0.9, "the steam should cover part of the x-z face, not all"
    size = (1 + MARGIN) * N * h / RES  # world length of a pixel
    centre = np.arange(RES) + 0.5 - RES / 2
    x = N * h / 2 + centre * size  # image right = +x
    z = N * h / 2 - centre * size  # image rows go down, z up
    iz, ix = np.meshgrid((z - z0) / h, (x - x0) / h, indexing="ij")
    return ndimage.map_coordinates(scene["density_multiplier"] * col, [iz, ix], order=1, mode="grid-constant", cval=0.0)


def _iou(a, b):
    return float((a & b).sum() / max((a | b).sum(), 1))


def _corr(a, b):
    return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])


@needs_blender
def test_the_scene_holds_the_sequence_and_reopens_from_a_copy(built, tmp_path):
    """The saved .blend: one volume sequence of 13 files on frames 1..13, the VDB paths relative,
    so that a copy of the run directory renders from its own files."""
    copy = tmp_path / "moved"
    shutil.copytree(built, copy)
    code = """
import bpy, json
v = bpy.data.volumes["steam"]
s = bpy.context.scene
print("FACTS " + json.dumps({"file": v.filepath, "abs": bpy.path.abspath(v.filepath), "seq": v.is_sequence,
      "dur": v.frame_duration, "start": s.frame_start, "end": s.frame_end, "engine": s.render.engine,
      "device": s.cycles.device, "cam": s.camera.data.type, "attr": bpy.data.materials["steam"].node_tree.nodes[
      "Principled Volume"].inputs["Density Attribute"].default_value}))
"""
    out = _blender(copy / "blender" / "steam.blend", code)
    facts = json.loads(next(ln[6:] for ln in out.splitlines() if ln.startswith("FACTS ")))
    assert facts["file"] == "//../vdb/steam_0001.vdb"
    assert facts["abs"].startswith(str(copy))
    assert facts["seq"] and facts["dur"] == FRAMES and (facts["start"], facts["end"]) == (1, FRAMES)
    assert (facts["engine"], facts["device"], facts["cam"], facts["attr"]) == ("CYCLES", "CPU", "ORTHO", "density")


@needs_blender
def test_the_render_is_the_steam_seen_along_y(built, tau):
    """The shipped scene's picture against the column-integrated steam, and against wrong pictures."""
    img = _grey(built / "blender" / f"steam_{FRAME:04d}.png")
    assert img.shape == (RES, RES)
    bg = float(np.median(img[0]))  # the top row: outside the domain, the world alone
    excess = np.abs(img - bg)
    steam = tau > TAU0
    iou = _iou(excess > DELTA, steam)
    corr = _corr(excess, 1 - np.exp(-tau))
    flipped, transposed = _iou(excess[::-1] > DELTA, steam), _iou(excess.T > DELTA, steam)
    print(
        f"IoU {iou:.3f} (flipped {flipped:.3f}, transposed {transposed:.3f}), correlation {corr:.3f} "
        f"(flipped {_corr(excess[::-1], 1 - np.exp(-tau)):.3f})"
    )
    assert iou > 0.85, iou  # measured 0.929
    assert corr > 0.8, corr  # measured 0.978
    # wrong pictures: upside down, transposed, an empty volume
    assert flipped < iou - 0.3
    assert transposed < iou - 0.2
    assert _corr(excess[::-1], 1 - np.exp(-tau)) < 0.3
    empty = np.abs(_grey(built / "blender" / f"empty_{FRAME:04d}.png") - bg)
    assert _iou(empty > DELTA, steam) < 0.05
    # the lit steam is lighter than the grey background, never darker by more than the noise
    assert float((img - bg)[steam].mean()) > 20 and float((img - bg).min()) > -DELTA


@needs_blender
def test_an_absorbing_steam_shows_the_optical_depth(built, tau, tmp_path):
    """The same scene with black steam and no sun: -ln(I / B) is tau, pixel by pixel."""
    png = tmp_path / "absorbing.png"
    code = f"""
import bpy
pv = bpy.data.materials["steam"].node_tree.nodes["Principled Volume"]
pv.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
bpy.data.lights["sun"].energy = 0.0
s = bpy.context.scene
s.cycles.samples = 32
s.frame_set({FRAME})
s.render.filepath = {str(png)!r}
bpy.ops.render.render(write_still=True)
"""
    _blender(built / "blender" / "steam.blend", code)
    lin = _linear(_grey(png))
    seen = -np.log(np.clip(lin / np.median(lin[0]), 1e-4, None))
    corr, mad, ratio = _corr(seen, tau), float(np.abs(seen - tau).mean()), float(seen.sum() / tau.sum())
    print(f"absorbing: correlation {corr:.4f}, mean |tau_image - tau| {mad:.4f}, sum ratio {ratio:.3f}")
    # measured 0.9994, 0.0062 and 0.967 (0.9998, 0.009 and 0.986 on a 24^3 run; there the volume a
    # quarter cell off gave 0.981 and 0.07)
    assert corr > 0.99 and mad < 0.03 and abs(ratio - 1) < 0.05
    assert float(seen.max()) == pytest.approx(float(tau.max()), rel=0.1)


def test_no_blender_or_bad_flags_exit_2_with_a_message(tmp_path):
    """Runs without Blender too: a missing Blender says how to install it, bad flags say what is wrong."""
    r = _cli("export", "export_main", str(tmp_path), "--blend", "--blender", str(tmp_path / "no-blender"))
    assert r.returncode == 2 and "apt-get install blender" in r.stderr and "Traceback" not in r.stderr
    for flags, word in (
        (["--vdb", "--camera", "ortho"], "--camera"),
        (["--blend", "--resolution", "480y360"], "WIDTHxHEIGHT"),
        (["--blend", "--render", "0"], "--render"),
        (["--blend", "--samples", "many"], "--samples"),
        (["--blend", "--grids", "vapor"], "density"),
    ):
        r = _cli("export", "export_main", str(tmp_path), *flags)
        assert r.returncode == 2 and word in r.stderr and "Traceback" not in r.stderr, (flags, r.stderr)


@needs_blender
def test_a_frame_outside_the_sequence_is_refused(built):
    out = str(built / "b" / "x.blend")
    r = _cli("export", "export_main", str(built), "--blend", "--render", str(FRAMES + 1), "--out", out)
    assert r.returncode == 2 and f"1..{FRAMES}" in r.stderr and "Traceback" not in r.stderr
