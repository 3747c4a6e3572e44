"""Frames as PNG files and the run's animation (mp4 through imageio's bundled ffmpeg, else gif)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

log = logging.getLogger("steamlab")


def frame_path(frames_dir: Path, step: int) -> Path:
    return Path(frames_dir) / f"frame_{step:05d}.png"


def write_frame(image: np.ndarray, path: Path) -> Path:
    """Write an (H, W, 3) uint8 image as PNG."""
    import imageio.v3 as iio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, image)
    return path


def make_animation(frames_dir: Path, out_dir: Path, fps: int = 12) -> Path | None:
    """``steam.mp4`` from the frames in order, or ``steam.gif`` where no ffmpeg is available."""
    import imageio.v2 as imageio

    frames = sorted(Path(frames_dir).glob("frame_*.png"))
    if not frames:
        return None
    out_dir = Path(out_dir)
    try:
        import imageio_ffmpeg  # noqa: F401  (the bundled ffmpeg binary)

        path = out_dir / "steam.mp4"
        with imageio.get_writer(
            path, fps=fps, codec="libx264", quality=8, macro_block_size=8, ffmpeg_log_level="error"
        ) as w:
            for f in frames:
                w.append_data(imageio.imread(f))
        return path
    except (ImportError, RuntimeError, OSError) as exc:
        log.info("no mp4 (%s); writing steam.gif", exc)
    path = out_dir / "steam.gif"
    with imageio.get_writer(path, mode="I", duration=1.0 / fps, loop=0) as w:
        for f in frames:
            w.append_data(imageio.imread(f))
    return path
