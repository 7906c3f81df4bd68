"""Pause segmentation rules: pauses, limits, no split inside a word, shifted word times, length checks."""

import numpy as np
import pytest

from beat2g1.beat2 import Audio, Beat2Motion, Take, TakeFiles, TakeId, Transcript, Word
from beat2g1.segment import SegmentConfig, cut_clips, plan_segments, utterances

FPS = 30


def words_at(*spans: tuple[float, float]) -> list[Word]:
    return [Word(f"w{k}", a, b) for k, (a, b) in enumerate(spans)]


def run_on(start: float, count: int, word: float = 0.3, gap: float = 0.05) -> list[Word]:
    spans = [(start + k * (word + gap), start + k * (word + gap) + word) for k in range(count)]
    return words_at(*spans)


def assert_no_word_cut(plan, words):
    for w in words:
        inside = [s for s in plan.segments if s.start_frame / FPS <= w.start and w.end <= s.end_frame / FPS]
        dropped = [d for d in plan.dropped if w in d.words]
        assert len(inside) + len(dropped) == 1, w


def test_utterances_break_at_min_pause():
    words = words_at((0.0, 0.4), (0.45, 0.9), (1.5, 2.0), (2.49, 3.0))
    assert [[w.text for w in g] for g in utterances(words, 0.5)] == [["w0", "w1"], ["w2", "w3"]]
    assert len(utterances(words, 0.05)) == 3


def test_clips_pad_but_never_overlap_and_stay_in_the_motion():
    words = words_at((0.1, 2.5), (3.0, 5.0), (5.6, 8.0))
    plan = plan_segments(words, motion_frames=int(8.1 * FPS), config=SegmentConfig(padding=0.2))
    spans = [(s.start_frame, s.end_frame) for s in plan.segments]
    assert spans == [(0, 81), (84, 156), (162, 243)]  # [0.1-0.2 -> 0, 2.5+0.2], [3.0-0.2, 5.0+0.2], clamped end
    assert all(a[1] <= b[0] for a, b in zip(spans, spans[1:], strict=False))
    assert_no_word_cut(plan, words)


def test_long_utterance_split_at_longest_internal_pause():
    first, second = run_on(1.0, 40), run_on(0.0, 40)
    shift = first[-1].end + 0.4  # the longest gap inside the run-on utterance (< min_pause)
    words = first + [Word(w.text + "b", w.start + shift, w.end + shift) for w in second]
    plan = plan_segments(words, motion_frames=40 * FPS)
    assert len(plan.segments) == 2 and not plan.dropped
    assert plan.segments[0].words[-1] == first[-1]
    assert all(s.num_frames <= 600 for s in plan.segments)
    assert_no_word_cut(plan, words)


def test_split_clips_do_not_share_a_frame():
    """Both halves of a split utterance meet at the same frame, whatever the fractional time."""
    words = [Word(f"w{k}", 0.01 + k * 0.4, 0.01 + k * 0.4 + 0.3) for k in range(40)]
    words += [Word(f"v{k}", words[-1].end + 0.2 + k * 0.4, words[-1].end + 0.2 + k * 0.4 + 0.3) for k in range(40)]
    plan = plan_segments(words, motion_frames=40 * FPS)
    assert len(plan.segments) == 2 and plan.segments[0].end_frame == plan.segments[1].start_frame
    assert_no_word_cut(plan, words)


def test_no_clip_over_600_frames_on_random_takes():
    rng = np.random.default_rng(0)
    for _ in range(20):
        spans, clock = [], 0.3
        for _ in range(rng.integers(50, 300)):
            length = rng.uniform(0.1, 0.8)
            spans.append((clock, clock + length))
            clock += length + (rng.uniform(0.5, 2.0) if rng.random() < 0.1 else rng.uniform(0.0, 0.3))
        words = words_at(*spans)
        plan = plan_segments(words, motion_frames=int(clock * FPS) + 30)
        assert all(0 < s.num_frames <= 600 for s in plan.segments)
        assert all(a.end_frame <= b.start_frame for a, b in zip(plan.segments, plan.segments[1:], strict=False))
        assert_no_word_cut(plan, words)


def test_short_and_unsplittable_segments_are_dropped_with_reasons():
    words = words_at((1.0, 1.3), (5.0, 26.0), (30.0, 33.0))
    plan = plan_segments(words, motion_frames=40 * FPS)
    reasons = {d.words[0].text: d.reason for d in plan.dropped}
    assert "shorter than 60 frames" in reasons["w0"]
    assert "single word longer than 600 frames" in reasons["w1"]
    assert [s.words[0].text for s in plan.segments] == ["w2"]


def test_words_after_the_motion_end_are_dropped():
    words = words_at((1.0, 4.0), (10.0, 14.0))
    plan = plan_segments(words, motion_frames=8 * FPS)
    assert len(plan.segments) == 1 and "after the motion ends" in plan.dropped[0].reason


def make_take(words, motion_frames, audio_seconds):
    motion = Beat2Motion(
        poses=np.zeros((motion_frames, 165), np.float32), trans=np.arange(motion_frames * 3.0).reshape(-1, 3),
        betas=np.zeros(300, np.float32), expressions=np.zeros((motion_frames, 100)), mocap_frame_rate=30,
        model="smplx2020", gender="neutral")
    audio = Audio(np.linspace(-1, 1, round(audio_seconds * 16000)).astype(np.float32), 16000)
    take_id = TakeId.parse("2_scott_0_65_65")
    files = TakeFiles(take_id, None, None, None, "train")
    return Take(files, motion, audio, Transcript(tuple(words), "words", audio_seconds))


def test_cut_shifts_words_and_slices_aligned_audio_and_motion():
    words = words_at((2.0, 2.5), (2.6, 4.0))
    take = make_take(words, motion_frames=300, audio_seconds=10.0)
    config = SegmentConfig()
    (clip,) = cut_clips(take, plan_segments(words, 300, config), config)
    record = clip.record
    onset = record.start_frame / FPS
    assert record.clip_id == f"2_scott_0_65_65-{record.start_frame:06d}" and record.start_frame == 54
    assert record.words[0] == Word("w0", 2.0 - onset, 2.5 - onset)
    assert record.emotion == "happiness" and record.split == "train" and record.transcript == "w0 w1"
    np.testing.assert_array_equal(clip.motion.trans, take.motion.trans[54:record.end_frame])
    assert clip.audio.num_samples == round((record.end_frame - record.start_frame) / FPS * 16000)
    assert clip.audio.samples[0] == take.audio.samples[round(onset * 16000)]
    assert record.reasons == ()


def test_motion_ending_early_marks_the_clip():
    words = words_at((2.0, 6.0))
    take = make_take(words, motion_frames=120, audio_seconds=7.0)  # motion stops at 4 s, speech at 6 s
    (clip,) = cut_clips(take, plan_segments(words, 120))
    assert clip.motion.num_frames == 120 - 54
    assert len(clip.record.reasons) == 1 and "motion ends early" in clip.record.reasons[0]


def test_audio_ending_early_marks_the_clip():
    words = words_at((2.0, 6.0))
    take = make_take(words, motion_frames=300, audio_seconds=6.0)  # padding runs past the audio
    (clip,) = cut_clips(take, plan_segments(words, 300))
    assert "audio ends early" in clip.record.reasons[0]


def test_config_validation():
    with pytest.raises(ValueError, match="min_clip_frames"):
        SegmentConfig(min_clip_frames=700)
