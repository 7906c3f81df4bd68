"""Audio: float32 and PCM16 WAVs as found in BEAT2, round trips, slicing, and every typed error."""

import os

import numpy as np
import pytest
import soundfile

from beat2g1.beat2 import AUDIO_SAMPLE_RATE, Audio, AudioFileError, load_audio, save_audio


def tone(seconds: float = 0.5, rate: int = AUDIO_SAMPLE_RATE) -> np.ndarray:
    t = np.arange(round(seconds * rate)) / rate
    return (0.5 * np.sin(2 * np.pi * 220.0 * t)).astype(np.float32)


def format_tag(path) -> int:
    """The WAVE fmt chunk's format tag: 1 = PCM, 3 = IEEE float (the fmt chunk directly follows the header)."""
    head = path.read_bytes()[:22]
    assert head[12:16] == b"fmt "
    return int.from_bytes(head[20:22], "little")


def test_float32_wav_like_2_scott_0_1_1(tmp_path):
    path = tmp_path / "2_scott_0_1_1.wav"
    samples = tone()
    soundfile.write(path, samples, AUDIO_SAMPLE_RATE, subtype="FLOAT")
    assert format_tag(path) == 3
    audio = load_audio(path)
    assert audio.samples.dtype == np.float32 and audio.samples.shape == (8000,)
    np.testing.assert_array_equal(audio.samples, samples)
    assert audio.sample_rate == 16000 and audio.num_samples == 8000 and audio.duration == pytest.approx(0.5)


def test_pcm16_wav_like_2_scott_0_2_2(tmp_path):
    path = tmp_path / "2_scott_0_2_2.wav"
    samples = tone()
    soundfile.write(path, samples, AUDIO_SAMPLE_RATE, subtype="PCM_16")
    assert format_tag(path) == 1
    audio = load_audio(path)
    assert audio.samples.dtype == np.float32
    np.testing.assert_allclose(audio.samples, samples, atol=1 / 32768)


@pytest.mark.parametrize(("subtype", "tag"), [("PCM_16", 1), ("FLOAT", 3)])
def test_save_round_trip(tmp_path, subtype, tag):
    path = tmp_path / "sub" / "a.wav"
    audio = Audio(tone(0.25), AUDIO_SAMPLE_RATE)
    save_audio(path, audio, subtype=subtype)
    assert format_tag(path) == tag
    info = soundfile.info(path)
    assert (info.format, info.subtype, info.channels, info.samplerate) == ("WAV", subtype, 1, 16000)
    back = load_audio(path)
    assert back.num_samples == audio.num_samples and back.samples.dtype == np.float32
    np.testing.assert_allclose(back.samples, audio.samples, atol=0 if subtype == "FLOAT" else 1 / 32768)
    assert os.listdir(path.parent) == ["a.wav"]


def test_mp3_named_wav(tmp_path):
    path = tmp_path / "2_scott_0_103_103_28s.wav"
    path.write_bytes(b"ID3\x04\x00\x00\x00\x00\x00\x23TSSE\x00\x00\x00\x0f" + bytes(200))
    with pytest.raises(AudioFileError, match=r"not a RIFF/WAVE file \(starts with b'ID3.*MP3") as caught:
        load_audio(path)
    assert "ffmpeg" in caught.value.fix


@pytest.mark.parametrize("content", [b"", b"RIFF", b"RIFX\x00\x00\x00\x00WAVE", b"RIFF\x00\x00\x00\x00AVI LIST"])
def test_not_riff_wave(tmp_path, content):
    path = tmp_path / "a.wav"
    path.write_bytes(content)
    with pytest.raises(AudioFileError, match="not a RIFF/WAVE file"):
        load_audio(path)


def test_riff_header_with_garbage_body(tmp_path):
    path = tmp_path / "a.wav"
    path.write_bytes(b"RIFF\x24\x00\x00\x00WAVE" + b"junk" * 10)
    with pytest.raises(AudioFileError, match="cannot be decoded as WAV"):
        load_audio(path)


@pytest.mark.parametrize("subtype", ["PCM_16", "FLOAT"])
def test_truncated_wav(tmp_path, subtype):
    """A cut-off file: libsndfile alone would read the first half's samples without a word."""
    path = tmp_path / "a.wav"
    save_audio(path, Audio(tone(), AUDIO_SAMPLE_RATE), subtype=subtype)
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    assert soundfile.info(path).frames < 8000  # read short, no error
    with pytest.raises(AudioFileError, match=r"declares \d+ bytes of samples, the file holds \d+: it is truncated") \
            as caught:
        load_audio(path)
    assert caught.value.field == "data chunk" and "re-download" in caught.value.fix


def test_a_streamed_wav_without_its_sizes_is_read(tmp_path):
    """ffmpeg writing to a pipe leaves 0xFFFFFFFF in the size fields: no declared length, nothing to check."""
    path = tmp_path / "a.wav"
    save_audio(path, Audio(tone(), AUDIO_SAMPLE_RATE))
    data = bytearray(path.read_bytes())
    at = data.index(b"data")
    data[4:8] = data[at + 4:at + 8] = (0xFFFFFFFF).to_bytes(4, "little")
    path.write_bytes(data)
    assert load_audio(path).num_samples == 8000


def test_missing_file(tmp_path):
    with pytest.raises(AudioFileError, match="cannot be opened"):
        load_audio(tmp_path / "nope.wav")


def test_stereo(tmp_path):
    path = tmp_path / "a.wav"
    soundfile.write(path, np.stack([tone(), tone()], axis=1), AUDIO_SAMPLE_RATE, subtype="PCM_16")
    with pytest.raises(AudioFileError, match="has 2 channels, expected 1") as caught:
        load_audio(path)
    assert caught.value.field == "channels"


def test_wrong_rate(tmp_path):
    path = tmp_path / "a.wav"
    soundfile.write(path, tone(0.1, 44100), 44100, subtype="PCM_16")
    with pytest.raises(AudioFileError, match="is 44100 Hz, expected 16000 Hz"):
        load_audio(path)
    assert load_audio(path, expected_rate=44100).sample_rate == 44100


def test_empty(tmp_path):
    path = tmp_path / "a.wav"
    soundfile.write(path, np.zeros(0, np.float32), AUDIO_SAMPLE_RATE, subtype="PCM_16")
    with pytest.raises(AudioFileError, match="no samples"):
        load_audio(path)


def test_nan_samples_in_float_wav(tmp_path):
    path = tmp_path / "a.wav"
    samples = tone(0.1)
    samples[7] = np.nan
    soundfile.write(path, samples, AUDIO_SAMPLE_RATE, subtype="FLOAT")
    with pytest.raises(AudioFileError, match=r"1 NaN/inf samples \(first at sample 7\)"):
        load_audio(path)


def test_save_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="subtype"):
        save_audio(tmp_path / "a.wav", Audio(tone(0.1), 16000), subtype="MP3")
    with pytest.raises(AudioFileError, match=r"within \[-1, 1\]"):
        save_audio(tmp_path / "a.wav", Audio(tone(0.1) * 3, 16000))
    with pytest.raises(AudioFileError, match=r"shape \(N,\)"):
        save_audio(tmp_path / "a.wav", Audio(np.zeros((10, 2), np.float32), 16000))
    with pytest.raises(AudioFileError, match="sample rate"):
        save_audio(tmp_path / "a.wav", Audio(tone(0.1), 0))
    assert os.listdir(tmp_path) == []


def test_slice_seconds_rounds_and_clamps():
    audio = Audio(np.arange(16000, dtype=np.float32) / 16000, 16000)  # 1 s
    part = audio.slice_seconds(0.25, 0.5)
    assert part.num_samples == 4000 and part.samples[0] == audio.samples[4000]
    assert part.sample_rate == 16000 and part.duration == pytest.approx(0.25)
    assert audio.slice_seconds(0.10003, 0.2).samples[0] == audio.samples[1600]  # round(1600.48) = 1600
    assert audio.slice_seconds(0.5, 2.0).num_samples == 8000  # clamped at the end
    assert audio.slice_seconds(-1.0, 0.5).num_samples == 8000  # clamped at the start
    assert audio.slice_seconds(1.5, 2.0).num_samples == 0  # wholly beyond the recording


@pytest.mark.parametrize(("start", "stop"), [(0.5, 0.25), (float("nan"), 1.0), (0.0, float("inf"))])
def test_slice_seconds_rejects_bad_bounds(start, stop):
    with pytest.raises(ValueError):
        Audio(np.zeros(100, np.float32), 16000).slice_seconds(start, stop)
