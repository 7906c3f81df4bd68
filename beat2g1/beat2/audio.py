"""BEAT2 audio files ``wave16k/<id>.wav``: 16 kHz mono RIFF/WAVE.

Encodings differ between real files: some are IEEE float32 (WAV format tag 3, e.g. 2_scott_0_1_1), others PCM16
(e.g. 2_scott_0_2_2).  The stdlib ``wave`` module cannot read format tag 3, so ``soundfile`` reads both.  A file
that is not RIFF/WAVE is rejected before decoding: libsndfile would happily decode an MP3 that merely carries a
``.wav`` name (one such file exists in the PantoMatrix repository); nor a truncated one, whose ``data`` chunk
declares more bytes than the file holds: libsndfile reads the samples that are there without a word, and the take
would be short (a cut-off download).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
import soundfile

from beat2g1.atomic import atomic_path
from beat2g1.beat2.errors import AudioFileError

AUDIO_SAMPLE_RATE = 16000
AUDIO_SUBTYPES = ("PCM_16", "FLOAT")  # the two encodings found in BEAT2
_CONVERT = "convert it to a 16 kHz mono WAV, e.g. ffmpeg -i IN -ac 1 -ar 16000 -c:a pcm_s16le OUT.wav"
#: What streaming writers (e.g. ffmpeg writing to a pipe) leave in a chunk's size field when they cannot go back and
#: fill it in: no declared length to check the file against.
_UNKNOWN_SIZES = (0, 0xFFFFFFFF)


@dataclass(frozen=True, eq=False)
class Audio:
    """A mono recording.

    Attributes:
        samples: ``(N,)`` float32, nominally in [-1, 1] (PCM16 is scaled by 1/32768; float WAVs as stored).
        sample_rate: samples per second (16000 in BEAT2).
    """

    samples: np.ndarray
    sample_rate: int

    @property
    def num_samples(self) -> int:
        """N, the number of samples."""
        return int(self.samples.shape[0])

    @property
    def duration(self) -> float:
        """Length in seconds, ``N / sample_rate``."""
        return self.num_samples / self.sample_rate

    def slice_seconds(self, start: float, stop: float) -> Audio:
        """Samples ``[round(start * sr), round(stop * sr))``, clamped to ``[0, N]`` (a view).

        The result is shorter than ``stop - start`` (possibly empty) where the recording ends early.

        Raises:
            ValueError: ``start`` or ``stop`` is not finite, or ``stop < start``.
        """
        if not (np.isfinite(start) and np.isfinite(stop) and start <= stop):
            raise ValueError(f"Audio.slice_seconds: need finite start <= stop (seconds), got start={start}, "
                             f"stop={stop}")
        first, last = (min(max(round(t * self.sample_rate), 0), self.num_samples) for t in (start, stop))
        return Audio(samples=self.samples[first:last], sample_rate=self.sample_rate)


def _riff_chunks(handle: BinaryIO) -> Iterator[tuple[bytes, int, int]]:
    """``(id, offset of its data, declared size)`` of each chunk of an open RIFF file, in order, seeking from one
    chunk header to the next (12-byte header, then ``id (4) | size (4, little-endian) | data`` padded to even size);
    stops where the file holds no whole chunk header."""
    offset = 12
    while True:
        handle.seek(offset)
        header = handle.read(8)
        if len(header) < 8:
            return
        size = int.from_bytes(header[4:], "little")
        yield header[:4], offset + 8, size
        offset += 8 + size + (size & 1)


def _check_riff_wave(path: Path) -> None:
    """A ``RIFF....WAVE`` header, and a ``data`` chunk that the file holds whole (module docstring)."""
    try:
        with open(path, "rb") as handle:
            head = handle.read(12)
            if len(head) < 12 or head[:4] != b"RIFF" or head[8:12] != b"WAVE":
                kind = " (an ID3 tag: this is an MP3)" if head.startswith(b"ID3") else ""
                raise AudioFileError(path, "file header", f"not a RIFF/WAVE file (starts with {head!r}){kind}",
                                     _CONVERT)
            length = os.fstat(handle.fileno()).st_size
            data = next(((start, size) for chunk, start, size in _riff_chunks(handle) if chunk == b"data"), None)
    except OSError as error:
        raise AudioFileError(path, "file", f"cannot be opened ({error.strerror or error})",
                             "check the path (BEAT2 keeps audio in wave16k/)") from error
    if data is not None and data[1] not in _UNKNOWN_SIZES and data[0] + data[1] > length:
        raise AudioFileError(path, "data chunk", f"declares {data[1]} bytes of samples, the file holds "
                             f"{max(length - data[0], 0)}: it is truncated",
                             "re-download the file from the BEAT2 release (H-Liu1997/BEAT2), or re-export the "
                             "take's audio")


def load_audio(path: str | os.PathLike[str], expected_rate: int = AUDIO_SAMPLE_RATE) -> Audio:
    """Read a BEAT2 WAV (IEEE float32 or PCM16) as float32 samples.

    Raises:
        AudioFileError: missing or unreadable file, no ``RIFF....WAVE`` header (e.g. an MP3 with an ID3 header
            named ``.wav``), a ``data`` chunk longer than the file (truncated), more than one channel, a sample rate
            other than ``expected_rate``, no samples, or NaN/inf samples.
    """
    path = Path(path)
    _check_riff_wave(path)
    try:
        with soundfile.SoundFile(path) as sound:
            channels, rate = sound.channels, sound.samplerate
            ok = channels == 1 and rate == expected_rate
            samples = sound.read(dtype="float32", always_2d=True) if ok else None
    except (soundfile.SoundFileError, RuntimeError, OSError, ValueError) as error:
        raise AudioFileError(path, "file", f"cannot be decoded as WAV ({error})", _CONVERT) from error
    if channels != 1:
        raise AudioFileError(path, "channels", f"has {channels} channels, expected 1 (mono)",
                             "mix it down, e.g. ffmpeg -i IN -ac 1 OUT.wav")
    if rate != expected_rate:
        raise AudioFileError(path, "sample rate", f"is {rate} Hz, expected {expected_rate} Hz",
                             f"resample it, e.g. ffmpeg -i IN -ar {expected_rate} OUT.wav")
    if samples.shape[0] == 0:
        raise AudioFileError(path, "samples", "the file has no samples", "re-export the take's audio")
    samples = np.ascontiguousarray(samples[:, 0])
    if not np.isfinite(samples).all():
        bad = np.flatnonzero(~np.isfinite(samples))
        raise AudioFileError(path, "samples", f"{bad.size} NaN/inf samples (first at sample {int(bad[0])})",
                             "re-export the take's audio")
    return Audio(samples=samples, sample_rate=int(rate))


def save_audio(path: str | os.PathLike[str], audio: Audio, subtype: str = "PCM_16") -> None:
    """Write ``audio`` as a mono RIFF/WAVE, ``subtype`` ``"PCM_16"`` or ``"FLOAT"`` (IEEE float32); atomic.

    Raises:
        ValueError: ``subtype`` is not one of :data:`AUDIO_SUBTYPES`.
        AudioFileError: ``audio`` is not a non-empty 1-D array of finite samples in [-1, 1] at a positive
            whole rate (libsndfile would wrap PCM values outside [-1, 1] around instead of clipping them).
    """
    path = Path(path)
    if subtype not in AUDIO_SUBTYPES:
        raise ValueError(f"save_audio: subtype must be one of {AUDIO_SUBTYPES}, got {subtype!r}")
    samples = np.asarray(audio.samples)
    if samples.ndim != 1 or samples.size == 0 or samples.dtype.kind != "f":
        raise AudioFileError(path, "samples", f"expected a non-empty float array of shape (N,), got dtype "
                             f"{samples.dtype} shape {samples.shape}", "pass mono float samples")
    if not (np.isfinite(samples).all() and np.abs(samples).max() <= 1.0):
        raise AudioFileError(path, "samples", "values must be finite and within [-1, 1]",
                             "normalise or clip the samples before writing")
    if int(audio.sample_rate) != audio.sample_rate or audio.sample_rate <= 0:
        raise AudioFileError(path, "sample rate", f"must be a positive whole number of Hz, got {audio.sample_rate}",
                             f"use {AUDIO_SAMPLE_RATE} Hz like BEAT2")
    with atomic_path(path) as tmp:
        soundfile.write(tmp, samples.astype(np.float32, copy=False), int(audio.sample_rate), subtype=subtype,
                        format="WAV")
        _clear_peak_timestamp(tmp)


def _clear_peak_timestamp(path: str | os.PathLike[str]) -> None:
    """Zero the write time libsndfile stores in a float WAV's ``PEAK`` chunk, so equal audio gives equal bytes.

    ``PEAK`` data starts with ``version (4) | timestamp (4)`` (chunks: :func:`_riff_chunks`).
    """
    with open(path, "r+b") as handle:
        for chunk, start, size in _riff_chunks(handle):
            if chunk == b"PEAK" and size >= 8:
                handle.seek(start + 4)
                handle.write(bytes(4))
                return
