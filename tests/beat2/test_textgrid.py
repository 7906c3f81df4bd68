"""TextGrids: MFA long format written by hand, tier choice, silence tokens, ordering checks, round trips."""

import os

import pytest
from praatio import textgrid as praat_textgrid

from beat2g1.beat2 import (
    SILENCE_TOKENS,
    IntervalOrderError,
    TextGridError,
    Word,
    WordsBeyondAudioError,
    is_silence,
    load_words,
    save_textgrid,
)


def interval_tier(name: str, intervals, xmax: float) -> str:
    lines = ['        class = "IntervalTier" ', f'        name = "{name}" ', "        xmin = 0 ",
             f"        xmax = {xmax} ", f"        intervals: size = {len(intervals)} "]
    for k, (start, end, text) in enumerate(intervals, start=1):
        lines += [f"        intervals [{k}]:", f"            xmin = {start} ", f"            xmax = {end} ",
                  f'            text = "{text}" ']
    return "\n".join(lines) + "\n"


def point_tier(name: str, points, xmax: float) -> str:
    lines = ['        class = "TextTier" ', f'        name = "{name}" ', "        xmin = 0 ",
             f"        xmax = {xmax} ", f"        points: size = {len(points)} "]
    for k, (time, mark) in enumerate(points, start=1):
        lines += [f"        points [{k}]:", f"            number = {time} ", f'            mark = "{mark}" ']
    return "\n".join(lines) + "\n"


def long_textgrid(*tiers: str, xmax: float = 3.2) -> str:
    """A long-format TextGrid as MFA writes it; each tier text from interval_tier/point_tier."""
    head = (f'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0 \nxmax = {xmax} \ntiers? <exists> \n'
            f"size = {len(tiers)} \nitem []: \n")
    return head + "".join(f"    item [{k}]:\n{tier}" for k, tier in enumerate(tiers, start=1))


WORDS = [(0, 0.41, ""), (0.41, 0.7, "so"), (0.7, 0.95, "sil"), (0.95, 1.3, "today"), (1.3, 1.42, "sp"),
         (1.42, 1.8, "we"), (1.8, 2.0, "spn"), (2.0, 2.6, "talk"), (2.6, 2.75, "<eps>"), (2.75, 3.2, "")]
PHONES = [(0, 0.41, ""), (0.41, 0.55, "S"), (0.55, 0.7, "OW1"), (0.7, 3.2, "")]


def write(tmp_path, text: str, name: str = "2_scott_0_1_1.TextGrid", encoding: str = "utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


def test_mfa_words_and_phones(tmp_path):
    path = write(tmp_path, long_textgrid(interval_tier("words", WORDS, 3.2), interval_tier("phones", PHONES, 3.2)))
    transcript = load_words(path)
    assert transcript.words == (Word("so", 0.41, 0.7), Word("today", 0.95, 1.3), Word("we", 1.42, 1.8),
                                Word("talk", 2.0, 2.6))
    assert transcript.text == "so today we talk"
    assert transcript.tier_name == "words" and transcript.duration == 3.2
    assert all(isinstance(word.start, float) for word in transcript.words)


def test_silence_tokens():
    assert SILENCE_TOKENS == frozenset({"", "sil", "sp", "spn", "<eps>"})
    assert all(map(is_silence, ["", " ", "sil", "SIL", " sp ", "spn", "<eps>"]))
    assert not any(map(is_silence, ["so", "silly", "spin"]))


def test_only_tier_with_another_name(tmp_path):
    path = write(tmp_path, long_textgrid(interval_tier("2_scott - transcript", WORDS, 3.2)))
    transcript = load_words(path)
    assert transcript.tier_name == "2_scott - transcript" and transcript.text == "so today we talk"


def test_words_tier_preferred_over_first_tier(tmp_path):
    path = write(tmp_path, long_textgrid(interval_tier("phones", PHONES, 3.2), interval_tier("words", WORDS, 3.2)))
    transcript = load_words(path)
    assert transcript.tier_name == "words" and transcript.text == "so today we talk"


def test_first_interval_tier_by_index(tmp_path):
    tiers = (point_tier("events", [(0.5, "clap")], 3.2), interval_tier("ipu", WORDS, 3.2),
             interval_tier("phones", PHONES, 3.2))
    transcript = load_words(write(tmp_path, long_textgrid(*tiers)))
    assert transcript.tier_name == "ipu"


def test_point_tier_named_words_is_not_used(tmp_path):
    tiers = (point_tier("words", [(0.5, "x")], 3.2), interval_tier("ipu", WORDS, 3.2))
    assert load_words(write(tmp_path, long_textgrid(*tiers))).tier_name == "ipu"


def test_utf16_file_from_praat(tmp_path):
    words = [(0, 1.0, "café"), (1.0, 3.2, "")]
    path = write(tmp_path, long_textgrid(interval_tier("words", words, 3.2)), encoding="utf-16")
    assert load_words(path).text == "café"


def test_short_format(tmp_path):
    text = ('File type = "ooTextFile short"\n"TextGrid"\n\n0\n2\n<exists>\n1\n"IntervalTier"\n"words"\n0\n2\n3\n'
            '0\n0.5\n""\n0.5\n1.5\n"hello"\n1.5\n2\n""\n')
    text = text.replace('File type = "ooTextFile short"\n"TextGrid"', 'File type = "ooTextFile"\nObject class = '
                        '"TextGrid"')
    transcript = load_words(write(tmp_path, text))
    assert transcript.words == (Word("hello", 0.5, 1.5),) and transcript.duration == 2.0


def test_no_interval_tier(tmp_path):
    path = write(tmp_path, long_textgrid(point_tier("events", [(0.5, "clap")], 3.2)))
    with pytest.raises(TextGridError, match=r"no interval tier \(tiers: 'events'\)") as caught:
        load_words(path)
    assert caught.value.field == "tiers"


@pytest.mark.parametrize("text", ["hello world\n", "", '{"start": 0}', "\x00\x01\x02"])
def test_malformed_text(tmp_path, text):
    with pytest.raises(TextGridError):
        load_words(write(tmp_path, text))


def test_malformed_interval(tmp_path):
    text = long_textgrid(interval_tier("words", WORDS, 3.2)).replace("xmax = 1.3 ", "xmax = one ")
    with pytest.raises(TextGridError, match="malformed TextGrid"):
        load_words(write(tmp_path, text))


def test_not_utf8(tmp_path):
    path = tmp_path / "a.TextGrid"
    path.write_bytes(long_textgrid(interval_tier("words", WORDS, 3.2)).encode() + b"\xff\xfe\xfa")
    with pytest.raises(TextGridError, match="is not UTF-8"):
        load_words(path)


def test_missing_file(tmp_path):
    with pytest.raises(TextGridError, match="cannot be read"):
        load_words(tmp_path / "nope.TextGrid")


@pytest.mark.parametrize("cut", [0.5, 0.8])
def test_truncated_file(tmp_path, cut):
    text = long_textgrid(interval_tier("words", WORDS, 3.2))
    with pytest.raises(TextGridError):
        load_words(write(tmp_path, text[: int(len(text) * cut)]))


def test_truncated_at_an_interval_boundary(tmp_path):
    text = long_textgrid(interval_tier("words", WORDS, 3.2))
    text = text[: text.index("        intervals [6]:")]
    with pytest.raises(TextGridError, match="last interval ends at 1.42 s but the tier spans to 3.2 s"):
        load_words(write(tmp_path, text))


def test_overlapping_words(tmp_path):
    words = [(0, 0.5, "so"), (0.4, 1.0, "today"), (1.0, 3.2, "")]
    with pytest.raises(IntervalOrderError, match=r"intervals \[2\] 'today' \(0.4-1 s\) overlaps intervals \[1\] "
                       r"'so' \(0-0.5 s\)") as caught:
        load_words(write(tmp_path, long_textgrid(interval_tier("words", words, 3.2))))
    assert caught.value.field == "tier 'words'"
    assert isinstance(caught.value, TextGridError)


def test_unordered_words(tmp_path):
    words = [(0, 0.5, ""), (1.0, 2.0, "today"), (0.5, 1.0, "so"), (2.0, 3.2, "")]
    with pytest.raises(IntervalOrderError, match=r"intervals \[3\] 'so' .* not in time order"):
        load_words(write(tmp_path, long_textgrid(interval_tier("words", words, 3.2))))


def test_end_not_after_start(tmp_path):
    words = [(0, 0.5, ""), (0.5, 0.5, "so"), (0.5, 3.2, "")]
    with pytest.raises(IntervalOrderError, match=r"intervals \[2\] 'so' \(0.5-0.5 s\) has end <= start"):
        load_words(write(tmp_path, long_textgrid(interval_tier("words", words, 3.2))))


def test_silences_are_validated_too(tmp_path):
    words = [(0, 0.6, "sil"), (0.5, 3.2, "so")]
    with pytest.raises(IntervalOrderError, match="'so'.*overlaps.*'sil'"):
        load_words(write(tmp_path, long_textgrid(interval_tier("words", words, 3.2))))


def test_touching_within_tolerance_is_fine(tmp_path):
    words = [(0, 0.5000005, "so"), (0.5, 3.2, "today")]
    assert load_words(write(tmp_path, long_textgrid(interval_tier("words", words, 3.2)))).text == "so today"


def test_words_beyond_audio(tmp_path):
    path = write(tmp_path, long_textgrid(interval_tier("words", WORDS, 3.2)))
    assert load_words(path, audio_duration=2.6).text == "so today we talk"  # exact end
    assert load_words(path, audio_duration=2.6 - 0.03).text == "so today we talk"  # within one frame
    with pytest.raises(WordsBeyondAudioError, match=r"1 words end after the audio \(2.500 s.*'talk' ends at 2.600"):
        load_words(path, audio_duration=2.5)
    with pytest.raises(WordsBeyondAudioError, match="2 words end after"):
        load_words(path, audio_duration=1.7)


def test_save_round_trip_mfa_style(tmp_path):
    path = tmp_path / "tg" / "a.TextGrid"
    words = [Word("so", 0.41, 0.7), Word("today", 0.95, 1.3), Word("sil", 1.3, 1.42), Word("we", 1.42, 1.8)]
    phones = [Word("S", 0.41, 0.55), Word("OW1", 0.55, 0.7)]
    save_textgrid(path, words, 3.2, phones)
    assert os.listdir(path.parent) == ["a.TextGrid"]
    text = path.read_text()
    assert text.startswith('File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0 \nxmax = 3.2 \n')
    transcript = load_words(path)
    assert transcript.words == (words[0], words[1], words[3])
    assert (transcript.tier_name, transcript.duration) == ("words", 3.2)
    # The file also opens with praatio's own reader, with the gaps written as empty intervals.
    grid = praat_textgrid.openTextgrid(str(path), includeEmptyIntervals=True)
    assert grid.tierNames == ("words", "phones")
    entries = grid.getTier("words").entries
    assert [tuple(entry) for entry in entries] == [(0.0, 0.41, ""), (0.41, 0.7, "so"), (0.7, 0.95, ""),
                                                   (0.95, 1.3, "today"), (1.3, 1.42, "sil"), (1.42, 1.8, "we"),
                                                   (1.8, 3.2, "")]
    assert [entry.label for entry in grid.getTier("phones").entries] == ["", "S", "OW1", ""]
    assert (grid.minTimestamp, grid.maxTimestamp) == (0.0, 3.2)


def test_save_without_phones_and_words(tmp_path):
    path = tmp_path / "a.TextGrid"
    save_textgrid(path, [], 1.5)
    transcript = load_words(path)
    assert transcript.words == () and transcript.duration == 1.5
    grid = praat_textgrid.openTextgrid(str(path), includeEmptyIntervals=True)
    assert [tuple(e) for e in grid.getTier("phones").entries] == [(0.0, 1.5, "")]


def test_save_rejects_bad_intervals(tmp_path):
    path = tmp_path / "a.TextGrid"
    with pytest.raises(IntervalOrderError, match="overlaps"):
        save_textgrid(path, [Word("a", 0.0, 1.0), Word("b", 0.5, 1.5)], 2.0)
    with pytest.raises(IntervalOrderError, match="not in time order"):
        save_textgrid(path, [Word("b", 1.0, 1.5), Word("a", 0.0, 0.5)], 2.0)
    with pytest.raises(IntervalOrderError, match="tier 'phones'"):
        save_textgrid(path, [], 2.0, [Word("AA", 0.5, 0.5)])
    with pytest.raises(TextGridError, match=r"outside \[0, 2\] s"):
        save_textgrid(path, [Word("a", 0.0, 2.5)], 2.0)
    with pytest.raises(ValueError, match="duration"):
        save_textgrid(path, [], 0.0)
    assert not path.exists()
