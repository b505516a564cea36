"""The video of a run: frames drawn by ``tmps.render.Renderer`` every 1/fps simulated seconds,
streamed into an H.264 (yuv420p) MP4 written under a temporary name and renamed when complete, and
the last frame as PNG.

The encoder (ffmpeg, a child process) does not report a failed write back through imageio, so the
finished file is checked before it is renamed: its top-level MP4 boxes must fill it exactly and
include the index (``moov``) and the frames (``mdat``). A video that fails the check, or whose
frames could not be handed to the encoder, is an ``OutputError`` naming the file and the cause;
the partial file is removed and an earlier finished video of the same name is left in place.
"""
import errno
import os
from pathlib import Path
import resource
import shutil
import struct

import numpy as np

from tmps import faults
from tmps.errors import OutputError, cause_of, described
from tmps.output.files import partial_path, save_image, sync, sync_folder


def mp4_boxes(path: Path) -> list:
    """The top-level boxes of an MP4 file, [(type, size)], or None where they do not fill it exactly
    (a file cut short)."""
    size = os.path.getsize(path)
    boxes, at = [], 0
    with open(path, "rb") as f:
        while at < size:
            f.seek(at)
            head = f.read(16)
            if len(head) < 8:
                return None
            length, kind = struct.unpack(">I4s", head[:8])
            if length == 1 and len(head) == 16:
                length = struct.unpack(">Q", head[8:16])[0]
            elif length == 0:
                length = size - at
            if length < 8 or at + length > size:
                return None
            boxes.append((kind.decode("latin-1"), length))
            at += length
    return boxes


def mp4_complete(path: Path) -> bool:
    """Whether ``path`` is a whole MP4: boxes that fill it, with ftyp, moov and mdat."""
    try:
        boxes = mp4_boxes(path)
    except OSError:
        return False
    kinds = {kind for kind, _ in boxes or ()}
    return boxes is not None and {"ftyp", "moov", "mdat"} <= kinds


def why_unwritable(path: Path) -> str:
    """The likely cause when the encoder (which reports no errno) could not write ``path``: a file
    size limit it reached, a full disk, or neither known."""
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    size = os.path.getsize(path) if os.path.exists(path) else 0
    if limit != resource.RLIM_INFINITY and size >= limit // 2:
        return described(errno.EFBIG, os.strerror(errno.EFBIG))
    try:
        free = shutil.disk_usage(os.path.dirname(os.path.abspath(path))).free
    except OSError:
        free = None
    if free is not None and free < 16 * 2**20:
        return described(errno.ENOSPC, os.strerror(errno.ENOSPC), path)
    return "the video encoder (ffmpeg) stopped before the file was complete"


class VideoWriter:
    """Streams frames into an H.264 (yuv420p) MP4. The file appears under its final name only when
    closed and checked whole, so an earlier finished video is never replaced by a half-written one."""

    def __init__(self, path: Path, fps: float):
        import imageio.v2 as imageio

        self.path = Path(path)
        self.partial = partial_path(self.path)
        self.writer = imageio.get_writer(self.partial, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                         pixelformat="yuv420p", macro_block_size=16, ffmpeg_log_level="quiet",
                                         output_params=["-movflags", "+faststart"])
        self.frames = 0

    def write(self, frame: np.ndarray) -> None:
        try:
            self.writer.append_data(frame)
        except OSError as exc:  # the encoder has stopped: it could not write the file
            self.abandon()
            raise OutputError(self.path, why_unwritable(self.partial)) from exc
        self.frames += 1
        faults.reach("frame")

    def abandon(self) -> None:
        """Stop the encoder and remove the partial file."""
        writer, self.writer = self.writer, None
        if writer is not None:
            try:
                writer.close()
            except Exception:
                pass
        self.partial.unlink(missing_ok=True)

    def close(self) -> None:
        if self.writer is None:
            return
        try:
            self.writer.close()
        except OSError as exc:
            self.writer = None
            cause = why_unwritable(self.partial)
            self.partial.unlink(missing_ok=True)
            raise OutputError(self.path, cause) from exc
        self.writer = None
        if not self.frames:
            self.partial.unlink(missing_ok=True)
            return
        if not mp4_complete(self.partial):
            cause = why_unwritable(self.partial)
            self.partial.unlink(missing_ok=True)
            raise OutputError(self.path, cause)
        faults.reach(f"write:{self.path.name}", self.partial)
        try:
            sync(self.partial)
            self.partial.replace(self.path)
            sync_folder(self.path.parent)
        except OSError as exc:
            self.partial.unlink(missing_ok=True)
            raise OutputError(self.path, cause_of(exc, self.path)) from exc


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
        frames = self.writer.frames
        if self.writer.writer is None:  # abandoned after a failed write
            return {"video_frames": 0}
        self.writer.close()
        if frames:
            save_image(self.last_frame, self.out_dir / f"{self.name}.png")
            self.files = [self.writer.path.name, f"{self.name}.png"]
        return {"video_frames": frames}
