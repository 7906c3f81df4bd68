"""BEAT2 take identifiers ``{speaker_id}_{name}_{type}_{start}_{end}`` and what they encode.

``type`` is the language and kind of the take (0 English speech ... 7 Japanese conversation); in BEAT2
``start == end`` is the take number.  The emotion of a speech take follows from its number (EMAGE
``beat_sep_lower.py``); conversation takes are neutral.
"""

from __future__ import annotations

import bisect
import os
import re
from dataclasses import dataclass

from beat2g1.beat2.errors import TakeIdError

LANGUAGES = ("english", "chinese", "spanish", "japanese")
KINDS = ("speech", "conversation")
# TAKE_TYPES[type] = (language, kind): type = 2 * language index + kind index.
TAKE_TYPES: tuple[tuple[str, str], ...] = tuple((language, kind) for language in LANGUAGES for kind in KINDS)

EMOTIONS = ("neutral", "happiness", "anger", "sadness", "contempt", "surprise", "fear", "disgust")
# Last speech take of each emotion, in EMOTIONS order: 1-64 neutral, 65-72 happiness, ..., 111-118 disgust.
_EMOTION_LAST_TAKE = (64, 72, 80, 86, 94, 102, 110, 118)
MAX_SPEECH_TAKE = _EMOTION_LAST_TAKE[-1]
MAX_CONVERSATION_TAKE = 12

_STEM = re.compile(r"([1-9]\d*)_([A-Za-z][A-Za-z0-9]*)_(\d)_([1-9]\d*)_([1-9]\d*)")
_STEM_FORM = "{speaker_id}_{name}_{type}_{start}_{end}, e.g. 2_scott_0_1_1"


def emotion_of_take(take_type: int, take: int) -> str:
    """Emotion label of take number ``take`` of type ``take_type`` (one of :data:`EMOTIONS`).

    Speech takes: 1-64 neutral, 65-72 happiness, 73-80 anger, 81-86 sadness, 87-94 contempt, 95-102 surprise,
    103-110 fear, 111-118 disgust.  Conversation takes (odd types) are neutral.

    Raises:
        ValueError: ``take_type`` not in 0..7, or ``take`` outside 1..118 (speech) / 1..12 (conversation).
    """
    if not 0 <= take_type < len(TAKE_TYPES):
        raise ValueError(f"take type {take_type} is not one of 0..{len(TAKE_TYPES) - 1}")
    language, kind = TAKE_TYPES[take_type]
    last = MAX_SPEECH_TAKE if kind == "speech" else MAX_CONVERSATION_TAKE
    if not 1 <= take <= last:
        raise ValueError(f"take {take} is outside 1..{last}, the range of {language} {kind} takes")
    if kind == "conversation":
        return "neutral"
    return EMOTIONS[bisect.bisect_left(_EMOTION_LAST_TAKE, take)]


@dataclass(frozen=True, order=True)
class TakeId:
    """One take, as named by its file stem; sorts by speaker id, then name, type and take number.

    Attributes:
        speaker_id: BEAT speaker number (1..30 in English).
        speaker_name: lower-case first name, e.g. ``"scott"``.
        take_type: 0..7, see :data:`TAKE_TYPES`.
        start, end: first and last take number; equal in BEAT2.
    """

    speaker_id: int
    speaker_name: str
    take_type: int
    start: int
    end: int

    @classmethod
    def parse(cls, stem: str, path: str | os.PathLike[str] | None = None) -> TakeId:
        """Parse a stem such as ``"2_scott_0_1_1"``.

        Only canonical stems parse (no leading zeros, ``type`` 0..7, ``start <= end``), so ``str(parse(s)) == s``.

        Raises:
            TakeIdError: naming ``path`` (or the stem when no path is given) and the field ``"file name"``.
        """
        where = stem if path is None else path
        fix = f"rename the file to the BEAT2 form {_STEM_FORM}, or move it out of the dataset folder"
        match = _STEM.fullmatch(stem)
        if match is None:
            raise TakeIdError(where, "file name", f"stem {stem!r} does not match {_STEM_FORM}", fix)
        speaker_id, name, take_type, start, end = match.groups()
        take_id = cls(int(speaker_id), name, int(take_type), int(start), int(end))
        if take_id.take_type >= len(TAKE_TYPES):
            raise TakeIdError(where, "file name", f"type {take_type} in {stem!r} is not one of 0..7", fix)
        if take_id.start > take_id.end:
            raise TakeIdError(where, "file name", f"start take {start} is after end take {end} in {stem!r}", fix)
        return take_id

    def __str__(self) -> str:
        return f"{self.speaker_id}_{self.speaker_name}_{self.take_type}_{self.start}_{self.end}"

    @property
    def speaker(self) -> str:
        """``"{speaker_id}_{name}"``, e.g. ``"2_scott"``."""
        return f"{self.speaker_id}_{self.speaker_name}"

    @property
    def language(self) -> str:
        """``"english"``, ``"chinese"``, ``"spanish"`` or ``"japanese"``."""
        return TAKE_TYPES[self.take_type][0]

    @property
    def kind(self) -> str:
        """``"speech"`` or ``"conversation"``."""
        return TAKE_TYPES[self.take_type][1]

    @property
    def take(self) -> int:
        """The take number (``start``)."""
        return self.start

    @property
    def emotion(self) -> str:
        """Emotion label from :func:`emotion_of_take`; ``ValueError`` for a take number outside the BEAT2 range."""
        return emotion_of_take(self.take_type, self.take)
