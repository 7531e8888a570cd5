"""The flight animation: every learner's quadrotor flying its trajectory through the obstacles.

flight.json carries positions, not attitude, so the frame's tilt is recovered from the flown
acceleration by differential flatness: a quadrotor's thrust axis is parallel to a + g·e_z, and
the yaw is drawn as zero (arms along x ± y). All learners fly at once on one clock (seconds), so
a faster trajectory lands first. GIF always (Pillow); MP4 too when ``ffmpeg`` is on PATH.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from uavnav.io import atomic_path
from uavnav.records.flight_file import FlightRecord
from uavnav.report.config import ReportConfig
from uavnav.report.run_data import RunData
from uavnav.report.scene_3d import draw_obstacles_3d, draw_start_goal_3d, setup_axes_3d
from uavnav.report.style import ANIMATION_DPI, FIGSIZE, learner_color

GRAVITY = 9.81  # m/s²

#: Faces the animation draws at most: every frame draws them again.
ANIMATION_FACES = 6_000


def thrust_axes(flight: FlightRecord) -> np.ndarray:
    """(n, 3) unit thrust axis at each sample: (a + g e_z)/|·|, a from finite differences."""
    t, p = flight.t, flight.flown
    if len(t) < 3:
        return np.tile([0.0, 0.0, 1.0], (len(t), 1))
    vel = np.gradient(p, t, axis=0)
    acc = np.gradient(vel, t, axis=0)
    b3 = acc + np.array([0.0, 0.0, GRAVITY])
    return b3 / np.linalg.norm(b3, axis=1, keepdims=True)


def frame_arms(position: np.ndarray, b3: np.ndarray, arm: float) -> np.ndarray:
    """The X frame's two arms as 4 points (arm1 a, arm1 b, arm2 a, arm2 b) in metres, yaw 0."""
    b1c = np.array([1.0, 0.0, 0.0])
    b2 = np.cross(b3, b1c)
    b2 /= np.linalg.norm(b2)
    b1 = np.cross(b2, b3)
    d1, d2 = (b1 + b2) / np.sqrt(2), (b1 - b2) / np.sqrt(2)
    return np.array(
        [position + arm * d1, position - arm * d1, position + arm * d2, position - arm * d2]
    )


def _sample(flight: FlightRecord, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    """``values`` (n, 3) at ``times``, held at the last sample after landing."""
    return np.stack([np.interp(times, flight.t, values[:, k]) for k in range(3)], axis=1)


def write_animation(run: RunData, path: Path, config: ReportConfig | None = None) -> list[Path]:
    """Write ``path`` (.gif) and, with ffmpeg, the same animation as .mp4; returns both paths.

    One flight per learner (its representative seed). A run where nothing flew still gets a GIF
    of the map with a note, so the report never links to a missing file.
    """
    cfg = config or ReportConfig()
    grid = run.grid
    flights = {}
    for name, learner in run.learners.items():
        f = learner.flight(learner.representative_seed())
        if f is not None:
            flights[name] = f
    duration = max((float(f.t[-1] - f.t[0]) for f in flights.values()), default=1.0)
    n_frames = cfg.animation_frames
    times = np.linspace(0.0, duration, n_frames)
    arm = 0.5 * min(grid.cell_size)

    fig = plt.figure(figsize=FIGSIZE["animation"], dpi=ANIMATION_DPI)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.93)
    surface = draw_obstacles_3d(ax, grid, alpha=0.15, max_faces=ANIMATION_FACES)
    detail = f"; obstacles {surface.note()}" if surface.note() else ""
    draw_start_goal_3d(ax, grid)
    setup_axes_3d(ax, grid)
    tracks = {}
    for name, f in flights.items():
        color = learner_color(name)
        pos = _sample(f, f.flown, f.t[0] + times)
        b3 = _sample(f, thrust_axes(f), f.t[0] + times)
        b3 /= np.linalg.norm(b3, axis=1, keepdims=True)
        ax.plot(*f.reference.T, color=color, linewidth=0.8, linestyle=":", alpha=0.6)
        (trail,) = ax.plot([], [], [], color=color, linewidth=2.0, label=f"{name} (seed {f.seed})")
        (arm1,) = ax.plot([], [], [], color="black", linewidth=2.2)
        (arm2,) = ax.plot([], [], [], color=color, linewidth=2.2)
        tracks[name] = (pos, b3, trail, arm1, arm2)
    if not flights:
        ax.text2D(
            0.5,
            0.5,
            "no learner reached the goal: nothing flown",
            transform=ax.transAxes,
            ha="center",
        )
    ax.legend(loc="upper left", fontsize=7)
    title = ax.set_title("")

    def draw(i: int) -> list:
        artists = [title]
        for pos, b3, trail, arm1, arm2 in tracks.values():
            trail.set_data_3d(*pos[: i + 1].T)
            pts = frame_arms(pos[i], b3[i], arm)
            arm1.set_data_3d(*pts[:2].T)
            arm2.set_data_3d(*pts[2:].T)
            artists += [trail, arm1, arm2]
        title.set_text(f"t = {times[i]:5.1f} s  (dotted: reference, X: quadrotor{detail})")
        return artists

    frames = _blitted_frames(fig, ax, draw, n_frames)
    path = Path(path)
    written = []
    with atomic_path(path) as tmp:
        indexed = _one_palette(frames)
        indexed[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=indexed[1:],
            duration=int(1000 / cfg.animation_fps),
            loop=0,
        )
    written.append(path)
    if shutil.which("ffmpeg"):
        mp4 = path.with_suffix(".mp4")
        with atomic_path(mp4) as tmp:
            _write_mp4(frames, tmp, cfg.animation_fps)
        written.append(mp4)
    plt.close(fig)
    return written


def _blitted_frames(
    fig: plt.Figure, ax: plt.Axes, draw: Callable[[int], list], n_frames: int
) -> list[Image.Image]:
    """Every frame as an RGB image, the still scene drawn once.

    The obstacles, the references and the axes do not move, so they are rendered once and
    each frame restores that picture and draws only what ``draw(i)`` updated (the trails, the
    frames and the title) on top: a frame costs a few lines, not the whole 3-D scene.
    """
    moving = draw(0)
    for artist in moving:
        artist.set_animated(True)
    fig.canvas.draw()
    still = fig.canvas.copy_from_bbox(fig.bbox)
    width, height = fig.canvas.get_width_height()
    frames = []
    for i in range(n_frames):
        fig.canvas.restore_region(still)
        for artist in draw(i):
            ax.draw_artist(artist)
        rgba = Image.frombuffer(
            "RGBA", (width, height), fig.canvas.buffer_rgba(), "raw", "RGBA", 0, 1
        )
        frames.append(rgba.convert("RGB"))
    return frames


def _one_palette(frames: list[Image.Image]) -> list[Image.Image]:
    """The frames in one 255-colour palette, the last frame's (every trail and frame is drawn
    in it): a third of the time of a palette per frame, and half the file."""
    palette = frames[-1].quantize(colors=255, method=Image.Quantize.MEDIANCUT)
    return [frame.quantize(palette=palette, dither=Image.Dither.NONE) for frame in frames]


def _write_mp4(frames: list[Image.Image], path: Path, fps: int) -> None:
    """The frames as H.264 through ffmpeg's standard input (raw RGB), one frame at a time: the
    frames are not copied into one buffer (150 frames at 512 × 416 would be 96 MB more)."""
    width, height = frames[0].size
    command = ["ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24"]
    command += ["-s", f"{width}x{height}", "-r", str(fps), "-i", "-", "-f", "mp4"]
    command += ["-vcodec", "libx264", "-pix_fmt", "yuv420p", "-b:v", "900k"]
    command += ["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", str(path)]
    with subprocess.Popen(command, stdin=subprocess.PIPE) as ffmpeg:
        assert ffmpeg.stdin is not None
        for frame in frames:
            ffmpeg.stdin.write(frame.tobytes())
        ffmpeg.stdin.close()
    if ffmpeg.returncode:
        raise subprocess.CalledProcessError(ffmpeg.returncode, command)
