"""The video of a run: frames drawn by ``tmps.render.Renderer`` every 1/fps simulated seconds,
streamed into an H.264 (yuv420p) MP4 written under a temporary name and renamed when complete, and
the last frame as PNG."""
from pathlib import Path

import numpy as np

from tmps.output.files import save_image


class VideoWriter:
    """Streams frames into an H.264 (yuv420p) MP4. The file appears under its final name only when
    closed, so an earlier finished video is never replaced by a half-written one."""

    def __init__(self, path: Path, fps: float):
        import imageio.v2 as imageio

        self.path = Path(path)
        self.partial = self.path.with_name("." + self.path.stem + ".partial.mp4")
        self.writer = imageio.get_writer(self.partial, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                         pixelformat="yuv420p", macro_block_size=16, ffmpeg_log_level="error",
                                         output_params=["-movflags", "+faststart"])
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        self.writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        if self.writer is None:
            return
        self.writer.close()
        self.writer = None
        if self.frames:
            self.partial.replace(self.path)
        else:
            self.partial.unlink(missing_ok=True)


class VideoOutput:
    """A callback of the simulation loop: a frame each time it is due, the video closed and the
    last frame saved at the end."""

    def __init__(self, renderer, out_dir: Path, name: str, fps: float):
        self.renderer, self.out_dir, self.name, self.fps = renderer, Path(out_dir), name, fps
        self.writer, self.last_frame, self.files = None, None, []

    def initialize(self, sim) -> None:
        self.writer = VideoWriter(self.out_dir / f"{self.name}.mp4", self.fps)

    def __call__(self, sim) -> None:
        self.last_frame = self.renderer.frame(sim.solver.state, sim.solver.time)
        self.writer.write(self.last_frame)

    def finish(self, sim) -> dict:
        if self.writer is None:
            return {"video_frames": 0}
        self.writer.close()
        if self.writer.frames:
            save_image(self.last_frame, self.out_dir / f"{self.name}.png")
            self.files = [self.writer.path.name, f"{self.name}.png"]
        return {"video_frames": self.writer.frames}
