"""Take ids: the naming scheme, the type table and the emotion-by-take-number table."""

import pickle

import pytest

from beat2g1.beat2 import EMOTIONS, TAKE_TYPES, Beat2Error, MotionFileError, TakeId, TakeIdError, emotion_of_take


def test_parse_real_stem():
    take = TakeId.parse("2_scott_0_1_1")
    assert take == TakeId(speaker_id=2, speaker_name="scott", take_type=0, start=1, end=1)
    assert str(take) == "2_scott_0_1_1"
    assert (take.speaker, take.language, take.kind, take.take, take.emotion) == (
        "2_scott", "english", "speech", 1, "neutral")


def test_conversation_and_other_languages():
    take = TakeId.parse("28_tiffnay_1_12_12")
    assert (take.language, take.kind, take.emotion) == ("english", "conversation", "neutral")
    assert [TakeId.parse(f"1_wayne_{t}_1_1").language for t in range(8)] == [
        "english", "english", "chinese", "chinese", "spanish", "spanish", "japanese", "japanese"]
    assert TAKE_TYPES[5] == ("spanish", "conversation")


def test_sorts_by_speaker_number_not_text():
    stems = ["10_kieks_0_2_2", "2_scott_0_10_10", "2_scott_0_9_9", "2_scott_1_1_1"]
    assert [str(t) for t in sorted(map(TakeId.parse, stems))] == [
        "2_scott_0_9_9", "2_scott_0_10_10", "2_scott_1_1_1", "10_kieks_0_2_2"]


@pytest.mark.parametrize("stem", ["2_scott_0_1", "scott_0_1_1", "2_scott_9_1_1", "02_scott_0_1_1", "2_scott_0_2_1",
                                  "2_sc_tt_0_1_1", "2_scott_0_1_1.npz", "2_scott_0_0_0", "", "._2_scott_0_1_1"])
def test_unparsable_stems(stem):
    with pytest.raises(TakeIdError) as caught:
        TakeId.parse(stem)
    assert caught.value.field == "file name"
    assert caught.value.path == stem
    assert str(caught.value).startswith(f"{stem}: file name: ")
    assert ". Fix: rename the file" in str(caught.value)


def test_parse_error_names_the_path(tmp_path):
    path = tmp_path / "bad.npz"
    with pytest.raises(TakeIdError, match="bad.npz: file name: stem 'bad'"):
        TakeId.parse("bad", path)


@pytest.mark.parametrize(("take", "emotion"), [
    (1, "neutral"), (64, "neutral"), (65, "happiness"), (72, "happiness"), (73, "anger"), (80, "anger"),
    (81, "sadness"), (86, "sadness"), (87, "contempt"), (94, "contempt"), (95, "surprise"), (102, "surprise"),
    (103, "fear"), (110, "fear"), (111, "disgust"), (118, "disgust"),
])
def test_speech_emotion_table(take, emotion):
    assert emotion_of_take(0, take) == emotion
    assert emotion_of_take(2, take) == emotion  # every language uses the same table
    assert TakeId.parse(f"2_scott_0_{take}_{take}").emotion == emotion


@pytest.mark.parametrize("take", [1, 12])
def test_conversation_is_neutral(take):
    assert emotion_of_take(1, take) == "neutral"


@pytest.mark.parametrize(("take_type", "take"), [(0, 0), (0, 119), (1, 13), (1, 0), (8, 1), (-1, 1)])
def test_emotion_outside_the_table(take_type, take):
    with pytest.raises(ValueError):
        emotion_of_take(take_type, take)


def test_out_of_range_take_parses_but_has_no_emotion():
    take = TakeId.parse("2_scott_0_119_119")
    with pytest.raises(ValueError, match="outside 1..118"):
        _ = take.emotion


def test_emotions_in_table_order():
    assert EMOTIONS == ("neutral", "happiness", "anger", "sadness", "contempt", "surprise", "fear", "disgust")


def test_error_message_attributes_and_pickling():
    error = MotionFileError("a/b.npz", "poses", "expected shape (T, 165), got (3, 4)", "re-export it")
    assert str(error) == "a/b.npz: poses: expected shape (T, 165), got (3, 4). Fix: re-export it"
    assert isinstance(error, Beat2Error) and isinstance(error, ValueError)
    clone = pickle.loads(pickle.dumps(error))
    assert type(clone) is MotionFileError
    assert (clone.path, clone.field, clone.problem, clone.fix, str(clone)) == (
        error.path, error.field, error.problem, error.fix, str(error))
