"""The drive as a browser-playable video: WebM (VP8) through OpenCV's ``VideoWriter``.

``opencv-python-headless`` 4.x / 5.x wheels bundle FFmpeg with the VP8 and VP9 (WebM)
and MPEG-4 part 2 encoders but no H.264; of those, WebM is the one browsers play
(MPEG-4 part 2 in an MP4 container is not). When no WebM encoder opens, the frames are
written as an animated PNG (APNG, Pillow), which every current browser plays in an
``<img>``; :attr:`AnimationWriter.media` says which.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

import numpy as np

from safetygrid.io import _umask

#: ``(file suffix, FourCC, MIME type)`` tried in order.
VIDEO_FORMATS: tuple[tuple[str, str, str], ...] = (("webm", "VP80", "video/webm"),)


@contextlib.contextmanager
def _quiet_stderr():
    """Silence file descriptor 2 (C libraries print there) for the ``with`` block."""
    import sys

    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):     # no real stderr (captured): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


class AnimationWriter:
    """Collect RGB frames (all the same size) and write ``<stem>.webm`` (or ``.png``).

    Parameters
    ----------
    folder : path
        Where the file goes (it exists).
    stem : str
        File name without suffix.
    fps : float
        Playback frame rate (frames per second).
    """

    def __init__(self, folder: str | os.PathLike, stem: str, fps: float) -> None:
        self.folder = Path(folder)
        self.stem = stem
        self.fps = float(fps)
        self._writer = None
        self._tmp: str | None = None
        self._suffix = ""
        self.mime = ""
        self._frames: list[np.ndarray] = []
        self._size: tuple[int, int] | None = None
        self.count = 0

    def _open(self, w: int, h: int) -> None:
        import cv2

        for suffix, fourcc, mime in VIDEO_FORMATS:
            fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=f".{self.stem}.",
                                       suffix=f".{suffix}")
            os.close(fd)
            with _quiet_stderr():   # FFmpeg notes that it maps the FourCC to its own tag
                writer = cv2.VideoWriter(tmp, cv2.VideoWriter_fourcc(*fourcc), self.fps,
                                         (w, h))
            if writer.isOpened():
                self._writer, self._tmp, self._suffix, self.mime = writer, tmp, suffix, mime
                return
            writer.release()
            os.unlink(tmp)
        self._suffix, self.mime = "png", "image/apng"

    def add(self, rgb: np.ndarray) -> None:
        """Append one ``(H, W, 3)`` uint8 RGB frame."""
        import cv2

        rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
        h, w = rgb.shape[:2]
        if self._size is None:
            self._size = (w, h)
            self._open(w, h)
        elif (w, h) != self._size:
            raise ValueError(f"animation frame {self.count}: size {w}x{h}, expected "
                             f"{self._size[0]}x{self._size[1]}")
        if self._writer is not None:
            self._writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        else:
            self._frames.append(rgb)
        self.count += 1

    @property
    def name(self) -> str:
        """File name written by :meth:`close` (``""`` before the first frame)."""
        return f"{self.stem}.{self._suffix}" if self._suffix else ""

    def close(self) -> Path | None:
        """Finish the file; returns its path (None without frames)."""
        if self._size is None:
            return None
        path = self.folder / self.name
        if self._writer is not None:
            self._writer.release()
            self._writer = None
            # mkstemp made it 0600: the permissions a plain open() would give
            os.chmod(self._tmp, 0o666 & ~_umask())
            os.replace(self._tmp, path)
            return path
        from PIL import Image

        from safetygrid.io import atomic_write

        imgs = [Image.fromarray(f) for f in self._frames]
        atomic_write(path, lambda f: imgs[0].save(
            f, format="PNG", save_all=True, append_images=imgs[1:],
            duration=int(round(1000 / self.fps)), loop=0))
        self._frames = []
        return path


def decode_frames(path: str | os.PathLike) -> tuple[int, tuple[int, int]]:
    """``(frame count, (width, height))`` of a WebM / MP4 (OpenCV) or animated PNG / GIF
    (Pillow), by decoding every frame."""
    path = Path(path)
    if path.suffix.lower() in (".png", ".gif", ".apng"):
        from PIL import Image, ImageSequence

        with Image.open(path) as im:
            n = sum(1 for _ in ImageSequence.Iterator(im))
            return n, im.size
    import cv2

    cap = cv2.VideoCapture(str(path))
    n, size = 0, (0, 0)
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            n += 1
            size = (frame.shape[1], frame.shape[0])
    finally:
        cap.release()
    return n, size
