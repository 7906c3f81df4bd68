"""Pause segmentation: split a BEAT2 take into utterance clips at word-level pauses.

Rules (all lengths from :class:`SegmentConfig`, recorded with every dataset built from them):

1. Speech words (silence tokens removed) are grouped into *utterances*: a gap of at least
   ``min_pause`` seconds between two consecutive words ends an utterance.
2. A clip spans its words plus ``padding`` seconds of context on each side, never more than half the
   gap to the neighbouring word and never outside the motion.  Frame bounds are ``floor(start * fps)``
   and ``ceil(end * fps)`` (end exclusive), so no word is cut; where half the gap limits the padding,
   both neighbours use the gap midpoint's nearest frame, so clips never share a frame.
3. A clip longer than ``max_clip_frames`` is split at its longest internal pause between two words,
   recursively; a split never falls inside a word.  A single word that alone exceeds the limit cannot
   be split: it is dropped with that reason.
4. Clips shorter than ``min_clip_frames`` are dropped with that reason.
5. Audio is cut over the utterance's span and motion over the same span clamped to the take's
   frames; if either recording ends early the two lengths differ, and a clip whose lengths differ by
   more than ``max_length_mismatch_frames`` is kept but marked with the reason (the duration filter
   decides later).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from beat2g1.atomic import atomic_path
from beat2g1.beat2 import Audio, Beat2Motion, Take, Word, discover, load_take
from beat2g1.clip_files import ClipRecord, write_clip
from beat2g1.errors import Beat2g1Error, ConfigurationError
from beat2g1.progress import track

SEGMENT_CONFIG_VERSION = 1


@dataclass(frozen=True)
class SegmentConfig:
    """Pause-segmentation settings (seconds unless stated)."""

    version: int = SEGMENT_CONFIG_VERSION
    min_pause: float = 0.5
    padding: float = 0.2
    min_clip_frames: int = 60
    max_clip_frames: int = 600
    fps: int = 30
    max_length_mismatch_frames: float = 1.0

    def __post_init__(self) -> None:
        if not 0 < self.min_clip_frames <= self.max_clip_frames:
            raise ConfigurationError(f"SegmentConfig: need 0 < min_clip_frames <= max_clip_frames, got "
                                     f"{self.min_clip_frames} and {self.max_clip_frames}")
        if self.min_pause <= 0 or self.padding < 0 or self.fps <= 0:
            raise ConfigurationError("SegmentConfig: min_pause and fps must be > 0 and padding >= 0")


@dataclass(frozen=True)
class Segment:
    """One planned clip of a take: frames ``[start_frame, end_frame)`` and the words inside."""

    start_frame: int
    end_frame: int
    words: tuple[Word, ...]  # absolute take times
    audio_end_frame: int  # end of the utterance span before clamping to the motion (>= end_frame)

    @property
    def num_frames(self) -> int:
        return self.end_frame - self.start_frame


@dataclass(frozen=True)
class DroppedSegment:
    """Words that formed no clip, and why."""

    start: float
    end: float
    words: tuple[Word, ...]
    reason: str


@dataclass(frozen=True)
class SegmentPlan:
    segments: tuple[Segment, ...]
    dropped: tuple[DroppedSegment, ...]


@dataclass(frozen=True)
class Clip:
    """An utterance clip cut from a take: its metadata, the motion slice and the audio over the same span.

    The clip id is ``"{take id}-{start frame:06d}"``, stable for a given take and configuration; word
    times in ``record`` are relative to the clip onset ``start_frame / fps``.  The audio may be
    shorter or longer than the motion when the take's audio or motion ends early (see ``record.reasons``).
    """

    record: ClipRecord
    motion: Beat2Motion
    audio: Audio


def utterances(words: Sequence[Word], min_pause: float) -> list[list[Word]]:
    """Group time-ordered words, starting a new group at every gap of at least ``min_pause`` s."""
    groups: list[list[Word]] = []
    for word in words:
        if groups and word.start - groups[-1][-1].end < min_pause:
            groups[-1].append(word)
        else:
            groups.append([word])
    return groups


def plan_segments(words: Sequence[Word], motion_frames: int, config: SegmentConfig = SegmentConfig()) -> SegmentPlan:
    """Clip boundaries for a take with ``motion_frames`` frames; see the module docstring for the rules."""
    words = sorted(words, key=lambda w: w.start)
    limit = motion_frames / config.fps
    segments: list[Segment] = []
    dropped: list[DroppedSegment] = []

    def bounds(group: list[Word], before: float, after: float) -> tuple[int, int]:
        # Where half the gap to a neighbour limits the padding, both clips meet at the gap's midpoint: the
        # same rounded frame ends one and starts the other, so they never share a frame.
        start = max(0.0, group[0].start - min(config.padding, before / 2))
        end = group[-1].end + min(config.padding, after / 2)
        first = round(start * config.fps) if before / 2 <= config.padding else math.floor(start * config.fps + 1e-9)
        last = round(end * config.fps) if after / 2 <= config.padding else math.ceil(end * config.fps - 1e-9)
        return first, last

    def place(group: list[Word], before: float, after: float) -> None:
        start_frame, utterance_end = bounds(group, before, after)
        end_frame = min(motion_frames, utterance_end)
        if utterance_end - start_frame > config.max_clip_frames:
            if len(group) == 1:
                dropped.append(DroppedSegment(group[0].start, group[0].end, tuple(group),
                                              f"a single word longer than {config.max_clip_frames} frames"))
                return
            gaps = [group[k + 1].start - group[k].end for k in range(len(group) - 1)]
            cut = max(range(len(gaps)), key=lambda k: (gaps[k], -abs(k - len(gaps) / 2)))
            place(group[:cut + 1], before, gaps[cut])
            place(group[cut + 1:], gaps[cut], after)
            return
        if group[0].start >= limit:
            dropped.append(DroppedSegment(group[0].start, group[-1].end, tuple(group),
                                          f"words start after the motion ends ({limit:.2f} s)"))
        elif end_frame - start_frame < config.min_clip_frames:
            dropped.append(DroppedSegment(group[0].start, group[-1].end, tuple(group),
                                          f"shorter than {config.min_clip_frames} frames "
                                          f"({end_frame - start_frame} frames)"))
        else:
            segments.append(Segment(start_frame, end_frame, tuple(group), utterance_end))

    groups = utterances(words, config.min_pause)
    for k, group in enumerate(groups):
        before = group[0].start - groups[k - 1][-1].end if k else math.inf
        after = groups[k + 1][0].start - group[-1].end if k + 1 < len(groups) else math.inf
        place(group, before, after)
    return SegmentPlan(tuple(segments), tuple(dropped))


def cut_clips(take: Take, plan: SegmentPlan, config: SegmentConfig = SegmentConfig()) -> list[Clip]:
    """Slice motion, audio and words of ``take`` for every planned segment."""
    take_id = take.files.take_id
    clips = []
    for segment in plan.segments:
        onset = segment.start_frame / config.fps
        audio = take.audio.slice_seconds(onset, segment.audio_end_frame / config.fps)
        motion = take.motion.slice(segment.start_frame, segment.end_frame)
        reasons = []
        mismatch = abs(audio.duration - motion.num_frames / config.fps) * config.fps
        if mismatch > config.max_length_mismatch_frames:
            cause = "the take's motion ends early" if segment.end_frame < segment.audio_end_frame else (
                "the take's audio ends early")
            reasons.append(f"audio ({audio.duration:.3f} s) and motion ({motion.num_frames / config.fps:.3f} s) "
                           f"differ by {mismatch:.1f} frames (> {config.max_length_mismatch_frames:g}): {cause}")
        words = tuple(Word(w.text, w.start - onset, w.end - onset) for w in segment.words)
        record = ClipRecord(
            clip_id=f"{take_id}-{segment.start_frame:06d}", take=str(take_id), speaker=take_id.speaker,
            emotion=take_id.emotion, split=take.files.split, start_frame=segment.start_frame,
            end_frame=segment.end_frame, words=words, reasons=tuple(reasons),
        )
        clips.append(Clip(record, motion, audio))
    return clips


@dataclass(frozen=True)
class TakeOutcome:
    """What happened to one take: its clips, dropped word runs, or the error that quarantined it."""

    take: str
    speaker: str
    clips: tuple[str, ...] = ()
    marked: int = 0
    dropped: tuple[DroppedSegment, ...] = ()
    frames: int = 0
    error: str | None = None  # "ErrorType: message" when the take was quarantined


def segment_take(take: Take, config: SegmentConfig = SegmentConfig()) -> tuple[list[Clip], SegmentPlan]:
    """Plan and cut the clips of one loaded take."""
    plan = plan_segments(take.transcript.words, take.motion.num_frames, config)
    return cut_clips(take, plan, config), plan


def segment_corpus(
    beat2_root: str | os.PathLike[str],
    out: str | os.PathLike[str],
    config: SegmentConfig = SegmentConfig(),
    progress: bool = True,
) -> list[TakeOutcome]:
    """Segment every take of a BEAT2 tree into ``out/clips/`` and write ``out/segment_report.json``.

    A take that fails to load (a typed :class:`beat2g1.beat2.Beat2Error`) or to segment (a
    :class:`beat2g1.errors.Beat2g1Error`) is quarantined
    with its error in the report; the run goes on.  Incomplete triples found by discovery are
    reported the same way.
    """
    corpus = discover(beat2_root)
    out = Path(out)
    clip_dir = out / "clips"
    outcomes = [TakeOutcome(take=_stem(p.path), speaker=_speaker(p.path), error=f"{type(p).__name__}: {p}")
                for p in corpus.problems]
    for files in track(corpus.takes, "segmenting takes", enabled=progress):
        take_id = files.take_id
        try:
            take = load_take(files)
            clips, plan = segment_take(take, config)
        except Beat2g1Error as error:  # segmentation computes nothing that fails numerically
            outcomes.append(TakeOutcome(str(take_id), take_id.speaker, error=f"{type(error).__name__}: {error}"))
            continue
        for clip in clips:
            write_clip(clip_dir, clip.record, clip.motion, clip.audio)
        outcomes.append(TakeOutcome(str(take_id), take_id.speaker, tuple(c.record.clip_id for c in clips),
                                    sum(bool(c.record.reasons) for c in clips), plan.dropped,
                                    sum(c.motion.num_frames for c in clips)))
    report = {
        "segment_config": asdict(config),
        "beat2_root": str(corpus.root),
        "takes": [{**asdict(o), "dropped": [asdict(d) | {"words": [w.text for w in d.words]} for d in o.dropped]}
                  for o in outcomes],
    }
    with atomic_path(out / "segment_report.json") as tmp:
        tmp.write_text(json.dumps(report, indent=1) + "\n")
    return outcomes


def _stem(path) -> str:
    return Path(path).stem


def _speaker(path) -> str:
    parts = Path(path).stem.split("_")
    return "_".join(parts[:2]) if len(parts) >= 2 else "?"
