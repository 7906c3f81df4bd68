"""BEAT2 word alignments ``textgrid/<id>.TextGrid`` (Praat TextGrids written by the Montreal Forced Aligner).

Tier choice: the interval tier named ``"words"`` (the MFA default) if there is one, else the first interval tier
by index (what EMAGE's ``tg[0]`` reads); :attr:`Transcript.tier_name` records which.  Empty labels and the MFA
tokens in :data:`SILENCE_TOKENS` are pauses, not words.

The file is parsed with praatio's text parser (``praatio.utilities.textgrid_io.parseTextgridStr``) rather than
``praatio.textgrid.openTextgrid``: the latter sorts intervals and rejects overlaps with a generic message, which
would hide or blur the ordering errors reported here.  Long and short Praat text formats, UTF-8 or UTF-16, are
read; Praat's binary format is not.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from praatio import textgrid as praat_textgrid
from praatio.utilities import errors as praat_errors
from praatio.utilities import textgrid_io
from praatio.utilities.constants import INTERVAL_TIER

from beat2g1.atomic import atomic_path
from beat2g1.beat2.errors import IntervalOrderError, TextGridError, WordsBeyondAudioError

SILENCE_TOKENS = frozenset({"", "sil", "sp", "spn", "<eps>"})  # MFA conventions: treated as pauses, not words
WORDS_TIER = "words"
PHONES_TIER = "phones"
TIME_TOLERANCE = 1e-6  # s; interval boundaries closer than this count as touching
AUDIO_END_TOLERANCE = 1.0 / 30.0  # s; one motion frame
_HEADER = re.compile(r'Object class\s*=\s*"TextGrid"')
_REALIGN = "re-run the Montreal Forced Aligner on this take, or correct the interval times in Praat"
_PARSE_ERRORS = (praat_errors.PraatioException, ValueError, IndexError, KeyError, TypeError, AttributeError)


@dataclass(frozen=True)
class Word:
    """One aligned word: ``text`` spoken from ``start`` to ``end`` (seconds from the start of the take)."""

    text: str
    start: float
    end: float


@dataclass(frozen=True)
class Transcript:
    """The words of one take.

    Attributes:
        words: speech words only (silence tokens removed), in time order.
        tier_name: the tier they were read from.
        duration: the TextGrid's ``xmax``, seconds.
    """

    words: tuple[Word, ...]
    tier_name: str
    duration: float

    @property
    def text(self) -> str:
        """The words joined by single spaces."""
        return " ".join(word.text for word in self.words)


def is_silence(label: str) -> bool:
    """True for an empty label or an MFA pause token (case-insensitive, surrounding blanks ignored)."""
    return label.strip().lower() in SILENCE_TOKENS


def _check_intervals(path: Path, tier: str, starts: np.ndarray, ends: np.ndarray, labels: Sequence[str],
                     fix: str) -> None:
    """Raise :class:`IntervalOrderError` for the first interval (file order) with end <= start, or that starts
    before its predecessor starts (out of order) or ends (overlap), beyond :data:`TIME_TOLERANCE`."""
    if starts.size == 0:
        return
    empty = ends <= starts
    early = np.concatenate([[False], starts[1:] < ends[:-1] - TIME_TOLERANCE])
    bad = np.flatnonzero(empty | early)
    if bad.size == 0:
        return
    i = int(bad[0])

    def name(k: int) -> str:  # Praat numbers intervals from 1 in the file: "intervals [k]"
        return f"intervals [{k + 1}] {labels[k]!r} ({starts[k]:.6g}-{ends[k]:.6g} s)"

    if empty[i]:
        problem = f"{name(i)} has end <= start"
    elif starts[i] < starts[i - 1] - TIME_TOLERANCE:
        problem = f"{name(i)} starts before {name(i - 1)}: intervals are not in time order"
    else:
        problem = f"{name(i)} overlaps {name(i - 1)}"
    raise IntervalOrderError(path, f"tier {tier!r}", problem, fix)


def _read_text(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as error:
        raise TextGridError(path, "file", f"cannot be read ({error.strerror or error})",
                            "check the path (BEAT2 keeps alignments in textgrid/)") from error
    encoding = "utf-16" if data.startswith((b"\xff\xfe", b"\xfe\xff")) else "utf-8-sig"
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as error:
        raise TextGridError(path, "file", f"is not {encoding.upper()} text ({error.reason} at byte {error.start})",
                            "save it from Praat as a text file (UTF-8 or UTF-16)") from error


def _parse(path: Path) -> dict:
    text = _read_text(path)
    if not _HEADER.search(text[:500]):
        raise TextGridError(path, "header", 'no \'Object class = "TextGrid"\' line: not a Praat text TextGrid',
                            "export the alignment as a Praat TextGrid text file (long or short format)")
    try:
        parsed = textgrid_io.parseTextgridStr(text, includeEmptyIntervals=True)
        tiers = parsed["tiers"]
        duration = float(parsed["xmax"])
        for tier in tiers:
            if tier["class"] == INTERVAL_TIER:
                tier["entries"] = [(float(start), float(end), str(label)) for start, end, label in tier["entries"]]
    except _PARSE_ERRORS as error:
        raise TextGridError(path, "file", f"malformed TextGrid ({type(error).__name__}: {error})",
                            "re-export the alignment, or repair the file in Praat") from error
    parsed["xmax"] = duration
    return parsed


def load_words(path: str | os.PathLike[str], audio_duration: float | None = None) -> Transcript:
    """Read the words of a TextGrid.

    Every interval of the chosen tier (silences included) must have ``start < end`` and start no earlier than
    the previous one ends (tolerance :data:`TIME_TOLERANCE`), and the last must end at the tier's ``xmax``
    (Praat interval tiers tile their span, so an early end means a truncated file).

    Args:
        path: the ``.TextGrid`` file.
        audio_duration: length of the take's audio in seconds; when given, no speech word may end more than
            :data:`AUDIO_END_TOLERANCE` (one motion frame) after it.

    Raises:
        TextGridError: unreadable or malformed file, no interval tier, or an interval tier cut short.
        IntervalOrderError: end <= start, out-of-order or overlapping intervals (names the interval, its label
            and times).
        WordsBeyondAudioError: a speech word ends after ``audio_duration + 1/30`` s.
    """
    path = Path(path)
    parsed = _parse(path)
    interval_tiers = [tier for tier in parsed["tiers"] if tier["class"] == INTERVAL_TIER]
    if not interval_tiers:
        names = ", ".join(repr(tier["name"]) for tier in parsed["tiers"]) or "none"
        raise TextGridError(path, "tiers", f"no interval tier (tiers: {names})",
                            f"add the word alignment as an interval tier named {WORDS_TIER!r}")
    tier = next((t for t in interval_tiers if t["name"] == WORDS_TIER), interval_tiers[0])
    entries = tier["entries"]
    starts = np.array([entry[0] for entry in entries], dtype=np.float64)
    ends = np.array([entry[1] for entry in entries], dtype=np.float64)
    labels = [entry[2] for entry in entries]
    _check_intervals(path, tier["name"], starts, ends, labels, _REALIGN)
    if entries and ends[-1] < tier["xmax"] - TIME_TOLERANCE:
        raise TextGridError(path, f"tier {tier['name']!r}", f"the last interval ends at {ends[-1]:.6g} s but the "
                            f"tier spans to {tier['xmax']:.6g} s: the file is truncated",
                            "re-download or re-export the TextGrid")
    words = tuple(Word(label, float(start), float(end))
                  for start, end, label in entries if not is_silence(label))
    if audio_duration is not None and words:
        word_ends = np.array([word.end for word in words])
        late = np.flatnonzero(word_ends > audio_duration + AUDIO_END_TOLERANCE)
        if late.size:
            first = words[int(late[0])]
            raise WordsBeyondAudioError(
                path, f"tier {tier['name']!r}", f"{late.size} words end after the audio ({audio_duration:.3f} s, "
                f"tolerance {AUDIO_END_TOLERANCE:.4f} s); first {first.text!r} ends at {first.end:.3f} s",
                "check that the TextGrid and the wav belong to the same take, or re-align this take")
    return Transcript(words=words, tier_name=tier["name"], duration=parsed["xmax"])


def _interval_tier(path: Path, name: str, items: Sequence[Word], duration: float) -> praat_textgrid.IntervalTier:
    starts = np.array([item.start for item in items], dtype=np.float64)
    ends = np.array([item.end for item in items], dtype=np.float64)
    _check_intervals(path, name, starts, ends, [item.text for item in items],
                     "pass the intervals in time order, without overlaps, each with end > start")
    if items and (starts[0] < 0 or ends[-1] > duration):
        raise TextGridError(path, f"tier {name!r}", f"intervals span {starts[0]:.6g}-{ends[-1]:.6g} s, outside "
                            f"[0, {duration:.6g}] s", "pass a duration that covers every interval")
    return praat_textgrid.IntervalTier(name, [(item.start, item.end, item.text) for item in items], 0.0, duration)


def save_textgrid(path: str | os.PathLike[str], words: Sequence[Word], duration: float,
                  phones: Sequence[Word] = ()) -> None:
    """Write an MFA-style long-format TextGrid with interval tiers ``"words"`` and ``"phones"``; atomic.

    Both tiers span ``[0, duration]`` seconds; the gaps between intervals are written as empty intervals, as MFA
    does, so the file tiles its span like Praat expects.

    Raises:
        ValueError: ``duration`` is not finite and positive.
        IntervalOrderError: ``words`` or ``phones`` out of order, overlapping, or with end <= start.
        TextGridError: an interval outside ``[0, duration]``.
    """
    path = Path(path)
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"save_textgrid: duration must be a finite number of seconds > 0, got {duration}")
    grid = praat_textgrid.Textgrid(0.0, float(duration))
    for name, items in ((WORDS_TIER, words), (PHONES_TIER, phones)):
        grid.addTier(_interval_tier(path, name, tuple(items), float(duration)))
    with atomic_path(path) as tmp:
        grid.save(str(tmp), format="long_textgrid", includeBlankSpaces=True, reportingMode="error")
