"""The whole sensor on a sequence of frames: per frame, what the processor reads (``docs/sensor.md``).

This is the API the drift and target software builds on::

    from heliovision.sw import sensor
    frames = sensor.read_frames(["flight.mp4"])          # or image files, a directory, a glob
    for result in sensor.run(frames, sensor.Config(threshold=1)).frames:
        result.matches, result.streaks, result.counters

``backend="model"`` runs the golden model (``heliovision.hdl.model.sensor``); ``"icarus"`` and
``"verilator"`` simulate the integrated RTL and return what a processor read through its bus.
"""

import dataclasses
import glob
import os

import numpy as np

from heliovision.hdl.model import sensor as model

#: Video containers handed to OpenCV's ``VideoCapture``; anything else is read as an image.
VIDEO_SUFFIXES = (".avi", ".mp4", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")
#: Frames read from one source at most, so that a mistaken path cannot fill the memory.
MAX_FRAMES = 100_000


@dataclasses.dataclass
class Config:
    """The sensor's configuration: Harris ``threshold``, colour ``classes`` (a list of class dicts as in
    a classes file, ``docs/cli.md``; default: the paper's red and cyan)."""

    threshold: int = 1
    classes: list = None

    def model_config(self):
        from heliovision.hdl.model.colour_class import threshold_table

        classes = self.classes
        if classes is None:
            from heliovision.sw.commands.segment import DEFAULT_CLASSES, read_classes

            _, table, enable = read_classes(str(DEFAULT_CLASSES))
        else:
            table, enable = threshold_table(classes)
        return model.Config(self.threshold, table, enable)


@dataclasses.dataclass
class Run:
    """The result of :func:`run`: one :class:`heliovision.hdl.model.sensor.Frame` per input frame,
    and the simulation figures of an RTL backend (``None`` for the model)."""

    frames: list
    backend: str
    simulation: dict = None


def _expand(source):
    if os.path.isdir(source):
        return sorted(os.path.join(source, n) for n in os.listdir(source)
                      if not n.startswith(".") and os.path.isfile(os.path.join(source, n)))
    if any(c in source for c in "*?["):
        return sorted(glob.glob(source))
    return [source]


def read_frames(sources, limit=MAX_FRAMES):
    """RGB frames ``(H, W, 3)`` uint8 from image files, directories, globs and videos, in order.

    Raises :class:`heliovision.sw.cli.CommandError` for a source that names nothing, an unreadable
    image or video, or frames of different sizes.
    """
    from heliovision.sw.cli import CommandError
    from heliovision.sw.imageio import load_rgb

    frames = []
    for source in sources:
        paths = _expand(source)
        if not paths:
            raise CommandError(f"{source}: no such file, or a directory or glob with no files")
        for path in paths:
            if path.lower().endswith(VIDEO_SUFFIXES):
                frames += _video(path, limit - len(frames))
            else:
                frames.append(load_rgb(path))
            if frames and frames[-1].shape != frames[0].shape:
                h, w = frames[-1].shape[:2]
                raise CommandError(f"{path}: frame of {w}x{h}, but the first frame is "
                                   f"{frames[0].shape[1]}x{frames[0].shape[0]}")
            if len(frames) >= limit:
                return frames[:limit]
    return frames


def _video(path, limit):
    import cv2

    from heliovision.sw.cli import CommandError

    if not os.path.isfile(path):
        raise CommandError(f"{path}: no such file")
    capture = cv2.VideoCapture(path)
    if not capture.isOpened():
        raise CommandError(f"cannot read video {path}")
    frames = []
    try:
        while len(frames) < limit:
            ok, bgr = capture.read()
            if not ok:
                break
            frames.append(np.ascontiguousarray(bgr[..., ::-1]))
    finally:
        capture.release()
    if not frames:
        raise CommandError(f"video {path} has no frame OpenCV can decode")
    return frames


def run(frames, config=None, backend="model", groups=4, lanes=4):
    """The sensor on ``frames`` (a sequence of equal-size RGB arrays): a :class:`Run`."""
    config = config or Config()
    frames = [np.asarray(f, np.uint8) for f in frames]
    if backend == "model":
        return Run(model.run(frames, config.model_config()), backend)
    raise ValueError(f"backend {backend!r}: the integrated sensor runs on the model only, so far")
