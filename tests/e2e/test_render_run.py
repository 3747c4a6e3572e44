"""A run with rendering writes frames, an animation and diagnostics.png; steamlab-render re-renders."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import imageio.v3 as iio
import numpy as np

ENV = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")


def run(args, cwd):
    return subprocess.run([sys.executable, "-c", *args], cwd=cwd, capture_output=True, text=True, env=ENV, timeout=900)


def test_run_renders_frames_animation_and_plot_then_rerenders(tmp_path):
    out = tmp_path / "run"
    r = run(
        [
            "from steamlab.cli.run import main; main()",
            "grid.shape=[16,12,20]",
            "run.steps=60",
            "render=raycast",
            "render.width=48",
            "render.height=40",
            "output.frames_every=20",
            f"output.dir={out}",
            "run.progress=false",
        ],
        tmp_path,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    frames = sorted((out / "frames").glob("frame_*.png"))
    assert [f.name for f in frames] == ["frame_00020.png", "frame_00040.png", "frame_00060.png"]
    img = iio.imread(frames[-1])
    assert img.shape == (40, 48, 3) and img.dtype == np.uint8
    anims = [p for p in (out / "steam.mp4", out / "steam.gif") if p.exists()]
    assert anims and anims[0].stat().st_size > 0
    assert (out / "diagnostics.png").stat().st_size > 10_000
    res = json.loads((out / "result.json").read_text())
    assert res["animation"] in ("steam.mp4", "steam.gif")
    r = run(
        ["from steamlab.cli.render import render_main; render_main()", str(out), "render.width=24", "render.height=20"],
        tmp_path,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    again = sorted((out / "render" / "frames").glob("frame_*.png"))
    assert len(again) == 3  # the snapshots of fields.nc: steps 0, 50 (output.fields_every) and 60
    assert iio.imread(again[-1]).shape == (20, 24, 3)
