"""Corpus discovery (folder layout, pairing by stem, split CSV) and loading whole takes."""

import numpy as np
import pytest

from beat2g1.beat2 import (
    AUDIO_DIR,
    MOTION_DIR,
    SPLIT_FILE,
    TEXTGRID_DIR,
    Audio,
    Beat2Error,
    MissingPartnerError,
    SplitFileError,
    TakeId,
    TakeIdError,
    Word,
    WordsBeyondAudioError,
    discover,
    load_take,
    save_audio,
    save_motion,
    save_textgrid,
)
from tests.beat2.test_motion import make_motion

FRAMES = 30  # 1 s of motion


def write_take(folder, stem, parts=("npz", "wav", "TextGrid"), audio_seconds=1.0, word_end=0.8):
    if "npz" in parts:
        save_motion(folder / MOTION_DIR / f"{stem}.npz", make_motion(FRAMES))
    if "wav" in parts:
        samples = np.zeros(round(audio_seconds * 16000), np.float32)
        save_audio(folder / AUDIO_DIR / f"{stem}.wav", Audio(samples, 16000))
    if "TextGrid" in parts:
        words = [Word("hello", 0.1, 0.4), Word("sil", 0.4, 0.5), Word("there", 0.5, word_end)]
        save_textgrid(folder / TEXTGRID_DIR / f"{stem}.TextGrid", words, max(1.0, word_end))


def write_split(folder, text):
    (folder / SPLIT_FILE).write_text(text)


@pytest.fixture
def english(tmp_path):
    folder = tmp_path / "beat_english_v2.0.0"
    for stem in ["10_kieks_0_2_2", "2_scott_0_10_10", "2_scott_0_1_1", "2_scott_1_3_3"]:
        write_take(folder, stem)
    write_split(folder, "id,type\n2_scott_0_1_1,test\n2_scott_0_10_10,val\n10_kieks_0_2_2,train\n")
    return folder


def test_discover_language_folder(english):
    corpus = discover(english)
    assert corpus.root == english and corpus.problems == ()
    assert [str(files.take_id) for files in corpus.takes] == [
        "2_scott_0_1_1", "2_scott_0_10_10", "2_scott_1_3_3", "10_kieks_0_2_2"]
    first = corpus.takes[0]
    assert first.take_id == TakeId(2, "scott", 0, 1, 1)
    assert first.motion == english / "smplxflame_30" / "2_scott_0_1_1.npz"
    assert first.audio == english / "wave16k" / "2_scott_0_1_1.wav"
    assert first.textgrid == english / "textgrid" / "2_scott_0_1_1.TextGrid"
    assert [files.split for files in corpus.takes] == ["test", "val", None, "train"]
    assert corpus.splits == {"2_scott_0_1_1": "test", "2_scott_0_10_10": "val", "10_kieks_0_2_2": "train"}


def test_discover_from_parent_folder(english):
    assert discover(english.parent).root == english


def test_several_languages_picks_english(english):
    (english.parent / "beat_chinese_v2.0.0" / MOTION_DIR).mkdir(parents=True)
    assert discover(english.parent).root == english


def test_several_languages_without_english(tmp_path):
    for name in ["beat_chinese_v2.0.0", "beat_japanese_v2.0.0"]:
        (tmp_path / name / MOTION_DIR).mkdir(parents=True)
    with pytest.raises(Beat2Error, match="beat_chinese_v2.0.0, beat_japanese_v2.0.0"):
        discover(tmp_path)


def test_missing_root(tmp_path):
    with pytest.raises(Beat2Error, match="folder does not exist. Fix: download BEAT2"):
        discover(tmp_path / "nowhere")


def test_root_without_motion_folder(tmp_path):
    (tmp_path / AUDIO_DIR).mkdir()
    with pytest.raises(Beat2Error, match="no smplxflame_30/ folder"):
        discover(tmp_path)
    (tmp_path / "beat_english_v2.0.0").mkdir()
    with pytest.raises(Beat2Error, match="smplxflame_30: folder missing"):
        discover(tmp_path)


def test_no_split_file(english):
    (english / SPLIT_FILE).unlink()
    corpus = discover(english)
    assert corpus.splits == {} and {files.split for files in corpus.takes} == {None}


def test_missing_partners_are_collected(english):
    (english / TEXTGRID_DIR / "2_scott_0_10_10.TextGrid").unlink()
    write_take(english, "3_solomon_0_5_5", parts=("wav",))
    corpus = discover(english)
    assert [str(files.take_id) for files in corpus.takes] == ["2_scott_0_1_1", "2_scott_1_3_3", "10_kieks_0_2_2"]
    assert [type(problem) for problem in corpus.problems] == [MissingPartnerError, MissingPartnerError]
    scott, solomon = corpus.problems
    assert scott.path == english / MOTION_DIR / "2_scott_0_10_10.npz"
    assert "has no textgrid/2_scott_0_10_10.TextGrid" in scott.problem
    assert solomon.path == english / AUDIO_DIR / "3_solomon_0_5_5.wav"
    assert "no smplxflame_30/3_solomon_0_5_5.npz and no textgrid/3_solomon_0_5_5.TextGrid" in solomon.problem


def test_unparsable_stems_are_collected_and_dotfiles_skipped(english):
    write_take(english, "2_scott_0_1_1_copy")
    (english / MOTION_DIR / "._2_scott_0_1_1.npz").write_bytes(b"AppleDouble")
    (english / MOTION_DIR / "notes.txt").write_text("not a take")
    corpus = discover(english)
    assert len(corpus.takes) == 4
    assert len(corpus.problems) == 1 and isinstance(corpus.problems[0], TakeIdError)
    assert corpus.problems[0].path == english / MOTION_DIR / "2_scott_0_1_1_copy.npz"


def test_split_file_with_bom_and_extra_columns(english):
    (english / SPLIT_FILE).write_bytes("\ufeffid,type,comment\n2_scott_0_1_1,test,x\n\n".encode())
    assert discover(english).splits == {"2_scott_0_1_1": "test"}


@pytest.mark.parametrize(("text", "message"), [
    ("name,split\n2_scott_0_1_1,test\n", "missing column"),
    ("", "missing column"),
    ("id,type\n2_scott_0_1_1,testing\n", "line 2: type: 'testing'"),
    ("id,type\n2_scott_0_1_1\n", "line 2: has 1 columns"),
    ("id,type\n,train\n", "line 2: id: is empty"),
    ("id,type\n2_scott_0_1_1,train\n2_scott_0_1_1,test\n", "listed as both 'train' and 'test'"),
])
def test_bad_split_file(english, text, message):
    write_split(english, text)
    with pytest.raises(SplitFileError, match=message) as caught:
        discover(english)
    assert caught.value.path == english / SPLIT_FILE


def test_load_take(english):
    take = load_take(discover(english).takes[0])
    assert take.motion.num_frames == FRAMES and take.motion.poses.dtype == np.float32
    assert take.audio.duration == pytest.approx(1.0)
    assert take.transcript.text == "hello there" and take.transcript.tier_name == "words"


def test_load_take_checks_words_against_audio(english):
    write_take(english, "4_lawrence_0_7_7", audio_seconds=0.5, word_end=0.8)
    files = next(f for f in discover(english).takes if f.take_id.speaker == "4_lawrence")
    with pytest.raises(WordsBeyondAudioError, match="'there' ends at 0.800 s"):
        load_take(files)
