"""Typed errors for BEAT2 files.

Every error names the file, the field (npz key, tier, column, ...) that is wrong, what is wrong, and how to fix
it: ``str(error) == f"{path}: {field}: {problem}. Fix: {fix}"``.  All derive from :class:`Beat2Error`, a
:class:`beat2g1.errors.FieldError` (input files of the toolkit's one error family), so callers can catch one
family or a single case.
"""

from __future__ import annotations

from beat2g1.errors import FieldError


class Beat2Error(FieldError):
    """A problem with one BEAT2 file; message = f"{path}: {field}: {problem}. Fix: {fix}" (attributes ``path``,
    ``field``, ``problem``, ``fix``: :class:`~beat2g1.errors.FieldError`)."""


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
