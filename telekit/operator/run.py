"""``telekit track``: a source through the tracker, optionally recording and annotating."""

# Frozen config dataclasses are immutable, so their instances are safe defaults.
# ruff: noqa: B008

from __future__ import annotations

from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path

import cv2
import numpy as np

from telekit.errors import UserError
from telekit.io.recording import CameraRecordingWriter
from telekit.operator.annotate import annotate_frame
from telekit.operator.config import OperatorConfig
from telekit.operator.sources import SourceOptions, open_source
from telekit.operator.tracker import OperatorTracker, TrackResult

__all__ = ["track"]


def _writable_dir(path: Path, flag: str) -> Path:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{flag} {path}: cannot create the folder ({exc.strerror})") from None
    return path


def track(source: str, config: OperatorConfig = OperatorConfig(),
          options: SourceOptions = SourceOptions(), record_dir: Path | None = None,
          annotate_dir: Path | None = None, max_frames: int | None = None
          ) -> Iterator[TrackResult]:
    """Track the operator in ``source`` frame by frame (see :func:`open_source` for names).

    ``record_dir`` receives the input frames as a recording in the project's format,
    ``annotate_dir`` one PNG per frame with the result drawn on it.
    """
    if annotate_dir is not None:
        _writable_dir(Path(annotate_dir), "--annotate")
    frames = open_source(source, options)
    tracker = OperatorTracker(config)
    with ExitStack() as stack:
        stack.callback(tracker.close)
        stack.callback(frames.close)
        writer = None
        for index, frame in enumerate(frames):
            if max_frames is not None and index >= max_frames:
                break
            result = tracker.step(frame)
            if record_dir is not None:
                if writer is None:
                    _writable_dir(Path(record_dir), "--record")
                    writer = stack.enter_context(
                        CameraRecordingWriter(Path(record_dir), frame.intrinsics))
                pose = frame.world_T_camera if frame.world_T_camera is not None else np.eye(4)
                writer.add(frame.stamp_s, frame.rgb, frame.depth_m, pose)
            if annotate_dir is not None:
                image = annotate_frame(frame.rgb, frame.intrinsics, result)
                cv2.imwrite(str(Path(annotate_dir) / f"{index:06d}.png"),
                            cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
            yield result
