"""Typed errors for BEAT2 files.

Every error names the file, the field (npz key, tier, column, ...) that is wrong, what is wrong, and how to fix
it: ``str(error) == f"{path}: {field}: {problem}. Fix: {fix}"``.  All derive from :class:`Beat2Error`, itself a
``ValueError``, so callers can catch one family or a single case.
"""

from __future__ import annotations

import os


class Beat2Error(ValueError):
    """A problem with one BEAT2 file; message = f"{path}: {field}: {problem}. Fix: {fix}".

    Attributes:
        path: the offending file or folder (``Path`` or ``str``; a bare stem when there is no file).
        field: which part of the file is wrong, e.g. ``"poses"``, ``"tier 'words'"``, ``"file name"``.
        problem: what is wrong, in words, with the values found.
        fix: what the user should do about it.
    """

    def __init__(self, path: str | os.PathLike[str], field: str, problem: str, fix: str):
        self.path = path
        self.field = field
        self.problem = problem
        self.fix = fix
        super().__init__(f"{path}: {field}: {problem}. Fix: {fix}")

    def __reduce__(self):
        # Exceptions pickle as cls(*self.args) by default, which does not match this signature; keep them
        # picklable so errors survive multiprocessing / ray workers.
        return type(self), (self.path, self.field, self.problem, self.fix)


class TakeIdError(Beat2Error):
    """A file stem does not parse as ``{speaker_id}_{name}_{type}_{start}_{end}``."""


class MissingPartnerError(Beat2Error):
    """A take lacks its npz, wav or TextGrid partner file."""


class MotionFileError(Beat2Error):
    """An unreadable or truncated motion npz, a missing key, or a key of the wrong shape or dtype kind."""


class FrameRateError(MotionFileError):
    """``mocap_frame_rate`` is not the expected 30 fps."""


class NonFiniteFramesError(MotionFileError):
    """NaN/inf values in ``poses``, ``trans`` or ``expressions``; the problem names the first bad frame and count."""


class AudioFileError(Beat2Error):
    """Audio that is not RIFF/WAVE (e.g. an MP3 named .wav), unreadable, at the wrong rate, not mono, or empty."""


class TextGridError(Beat2Error):
    """A malformed TextGrid, or one without an interval tier."""


class IntervalOrderError(TextGridError):
    """Word intervals out of order or overlapping, or an interval with end <= start."""


class WordsBeyondAudioError(TextGridError):
    """A word ends after the audio does (tolerance one motion frame, 1/30 s)."""


class SplitFileError(Beat2Error):
    """A bad ``train_test_split.csv``: missing ``id``/``type`` columns or an unknown split type."""
