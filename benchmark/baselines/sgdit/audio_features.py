"""Offline acoustic features for SGDiT: log-mel, onset strength, energy and pitch, with no model download.

A stand-in for the paper's frozen wav2vec 2.0 XLSR features when no encoder weights are at hand.  Everything
is computed with numpy on 16 kHz mono audio (other rates are resampled first) at a hop of 10 ms (160
samples); frame ``i`` is centred at ``i * 0.01`` s from the clip onset (the signal is zero-padded by half a
window at both ends, so ``N = 1 + num_samples // 160``).  The output is deterministic.

Channels (``D_a = 85``, see the ``CHANNEL_*`` constants):

* ``0..79``  log-mel power: ``ln(max(mel, 1e-8))`` of an 80-band Slaney mel filterbank (0-8 kHz) applied to
  the power spectrum ``|STFT|^2`` of a 25 ms (400-sample) Hann window, FFT size 512, samples in [-1, 1].
* ``80``  onset strength: spectral flux, the mean over mel bands of ``max(0, logmel[i] - logmel[i-1])``
  (natural-log units per 10 ms; 0 for the first frame).
* ``81``  log RMS energy: ``ln(max(rms, 1e-5))`` of the same 400-sample (unwindowed) frame.
* ``82``  log-f0: ``ln(f0 / 1 Hz)`` from a normalised-autocorrelation pitch tracker (64 ms Hann window,
  60-500 Hz, Boersma's window correction, a small octave cost); unvoiced frames carry log-f0 linearly
  interpolated between the neighbouring voiced frames (edges held; ``ln(173.2 Hz)`` when nothing is voiced).
* ``83``  voiced flag: 1.0 where periodicity >= 0.45 and RMS >= -50 dBFS (of the 64 ms frame), else 0.0.
* ``84``  periodicity: the autocorrelation peak in [0, 1] (0 unvoiced noise/silence, 1 perfectly periodic).
"""

from __future__ import annotations

import json
import os
from functools import lru_cache
from math import gcd

import numpy as np
import scipy.fft

from beat2g1.errors import InputFileError

from .conditioning import AudioFeatures

SAMPLE_RATE = 16000
"""Hz; audio at other rates is resampled to this first."""
HOP_LENGTH = 160
"""Samples between frames (10 ms at 16 kHz)."""
HOP_SECONDS = HOP_LENGTH / SAMPLE_RATE
WIN_LENGTH = 400
"""Samples in the spectral / energy window (25 ms)."""
N_FFT = 512
N_MELS = 80
PITCH_WIN_LENGTH = 1024
"""Samples in the pitch window (64 ms; holds >= 3 periods at the 60 Hz floor's half window)."""
F0_MIN = 60.0
"""Hz, lowest pitch searched."""
F0_MAX = 500.0
"""Hz, highest pitch searched."""
VOICING_THRESHOLD = 0.45
SILENCE_DBFS = -50.0
OCTAVE_COST = 0.01
MEL_FLOOR = 1e-8
RMS_FLOOR = 1e-5

_WORKERS = 1
"""Threads per FFT (1: deterministic and friendly to data-loader workers)."""

CHANNEL_LOGMEL = slice(0, N_MELS)
CHANNEL_ONSET = N_MELS
CHANNEL_LOG_RMS = N_MELS + 1
CHANNEL_LOG_F0 = N_MELS + 2
CHANNEL_VOICED = N_MELS + 3
CHANNEL_PERIODICITY = N_MELS + 4
DIM = N_MELS + 5
"""D_a of the offline features (85)."""

NAME = f"logmel-onset-pitch-v1:sr{SAMPLE_RATE}-hop{HOP_LENGTH}-win{WIN_LENGTH}-mel{N_MELS}"


def as_mono(samples: np.ndarray, sample_rate: int, target_rate: int = SAMPLE_RATE) -> np.ndarray:
    """Check ``samples`` (``(N,)`` floats, nominally in [-1, 1]) and resample to ``target_rate`` Hz (float64).

    Raises:
        ValueError: not 1-D floats, empty, non-finite, or a non-positive sample rate.
    """
    x = np.asarray(samples)
    if x.ndim != 1:
        raise ValueError(f"audio must be mono samples of shape (N,), got shape {x.shape}")
    if x.size == 0:
        raise ValueError("audio is empty (0 samples); acoustic features need at least one sample")
    if not np.issubdtype(x.dtype, np.floating):
        raise ValueError(f"audio samples must be floats nominally in [-1, 1], got dtype {x.dtype} (scale PCM "
                         "integers by 1/32768 first)")
    x = x.astype(np.float64)
    if not np.isfinite(x).all():
        raise ValueError("audio contains NaN or infinite samples")
    rate = int(sample_rate)
    if rate <= 0 or rate != sample_rate:
        raise ValueError(f"sample_rate must be a positive integer number of Hz, got {sample_rate!r}")
    if rate != target_rate:
        from scipy.signal import resample_poly

        g = gcd(rate, target_rate)
        x = resample_poly(x, target_rate // g, rate // g)
        if x.size == 0:
            raise ValueError(f"audio of {np.asarray(samples).size} samples at {rate} Hz is empty at {target_rate} Hz")
    return x


@lru_cache(maxsize=1)
def _mel_basis() -> np.ndarray:
    import librosa

    return librosa.filters.mel(sr=SAMPLE_RATE, n_fft=N_FFT, n_mels=N_MELS, fmin=0.0, fmax=SAMPLE_RATE / 2,
                               htk=False, norm="slaney").astype(np.float64)


def _hann(length: int) -> np.ndarray:
    """Periodic Hann window (as used for STFTs)."""
    return 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(length) / length)


def _frames(x: np.ndarray, length: int, count: int) -> np.ndarray:
    """``(count, length)`` view of frames centred at ``i * HOP_LENGTH`` (zero padding outside the signal)."""
    half = length // 2
    needed = (count - 1) * HOP_LENGTH + length
    padded = np.zeros(needed, dtype=np.float64)
    stop = min(x.size, needed - half)
    padded[half:half + stop] = x[:stop]
    return np.lib.stride_tricks.sliding_window_view(padded, length)[::HOP_LENGTH][:count]


@lru_cache(maxsize=1)
def _window_autocorrelation() -> np.ndarray:
    w = _hann(PITCH_WIN_LENGTH)
    r = np.array([np.dot(w[: w.size - lag], w[lag:]) for lag in range(_LAG_MAX + 2)])
    return r / r[0]


_LAG_MIN = int(np.floor(SAMPLE_RATE / F0_MAX))
_LAG_MAX = int(np.ceil(SAMPLE_RATE / F0_MIN))
_PITCH_NFFT = scipy.fft.next_fast_len(PITCH_WIN_LENGTH + _LAG_MAX + 2, real=True)
"""FFT size for the autocorrelation: long enough that lags up to ``_LAG_MAX + 1`` do not wrap around."""


def _pitch(x: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(f0 Hz, voiced bool, periodicity)`` per frame (f0 is NaN where unvoiced)."""
    frames = _frames(x, PITCH_WIN_LENGTH, count)
    energy = np.mean(frames**2, axis=1)
    centred = ((frames - frames.mean(axis=1, keepdims=True)) * _hann(PITCH_WIN_LENGTH)).astype(np.float32)
    spectrum = scipy.fft.rfft(centred, _PITCH_NFFT, axis=1, workers=_WORKERS)
    r = scipy.fft.irfft(spectrum.real**2 + spectrum.imag**2, _PITCH_NFFT, axis=1, workers=_WORKERS)
    lag_min, lag_max = _LAG_MIN, _LAG_MAX
    r0 = r[:, :1]
    safe = np.where(r0 > 0, r0, 1.0)
    rw = _window_autocorrelation()
    # Boersma (1993): the signal's normalised autocorrelation is that of the windowed frame over the window's.
    norm = r[:, lag_min - 1:lag_max + 2] / safe / rw[lag_min - 1:lag_max + 2]
    norm[r0[:, 0] <= 0] = 0.0
    lags = np.arange(lag_min - 1, lag_max + 2, dtype=np.float64)
    inner = norm[:, 1:-1]
    is_peak = (inner >= norm[:, :-2]) & (inner >= norm[:, 2:])
    strength = inner - OCTAVE_COST * np.log2(F0_MIN * lags[1:-1] / SAMPLE_RATE)
    strength = np.where(is_peak, strength, -np.inf)
    best = np.argmax(strength, axis=1)
    rows = np.arange(count)
    mid = inner[rows, best]
    left, right = norm[rows, best], norm[rows, best + 2]
    denom = left - 2.0 * mid + right
    shift = np.where(np.abs(denom) > 1e-12, 0.5 * (left - right) / np.where(denom == 0, 1.0, denom), 0.0)
    shift = np.clip(shift, -0.5, 0.5)
    peak = mid - 0.25 * (left - right) * shift
    has_peak = np.isfinite(strength[rows, best])
    periodicity = np.clip(np.where(has_peak, peak, 0.0), 0.0, 1.0)
    lag = lags[1:-1][best] + shift
    loud = energy >= 10.0 ** (SILENCE_DBFS / 10.0)
    voiced = has_peak & (periodicity >= VOICING_THRESHOLD) & loud
    f0 = np.where(voiced, SAMPLE_RATE / lag, np.nan)
    return f0, voiced, np.where(loud, periodicity, 0.0)


def offline_features(samples: np.ndarray, sample_rate: int = SAMPLE_RATE) -> tuple[np.ndarray, np.ndarray]:
    """The offline acoustic features of one mono clip.

    Args:
        samples: ``(S,)`` mono samples, nominally in [-1, 1].
        sample_rate: Hz (resampled to 16 kHz when different).

    Returns:
        ``(values, times)``: ``(N, 85)`` float32 features (channels in the module docstring) and ``(N,)``
        float64 frame centres in seconds from the clip onset, ``times[i] = i * 0.01``; ``N = 1 + S16 // 160``
        with ``S16`` the sample count at 16 kHz.

    Raises:
        ValueError: bad samples or sample rate (see :func:`as_mono`).
    """
    x = as_mono(samples, sample_rate)
    count = 1 + x.size // HOP_LENGTH
    frames = _frames(x, WIN_LENGTH, count)
    window = np.zeros(N_FFT)
    offset = (N_FFT - WIN_LENGTH) // 2
    window[offset:offset + WIN_LENGTH] = _hann(WIN_LENGTH)
    padded = np.zeros((count, N_FFT), dtype=np.float32)
    padded[:, offset:offset + WIN_LENGTH] = frames * window[offset:offset + WIN_LENGTH]
    spectrum = scipy.fft.rfft(padded, axis=1, workers=_WORKERS)
    power = spectrum.real**2 + spectrum.imag**2
    logmel = np.log(np.maximum((power @ _mel_basis().T.astype(np.float32)).astype(np.float64), MEL_FLOOR))
    onset = np.zeros(count)
    if count > 1:
        onset[1:] = np.maximum(np.diff(logmel, axis=0), 0.0).mean(axis=1)
    rms = np.sqrt(np.mean(frames**2, axis=1))
    f0, voiced, periodicity = _pitch(x, count)
    log_f0 = np.log(f0)
    if voiced.any():
        where = np.flatnonzero(voiced)
        log_f0 = np.interp(np.arange(count), where, log_f0[where])
    else:
        log_f0 = np.full(count, np.log(np.sqrt(F0_MIN * F0_MAX)))
    values = np.empty((count, DIM), dtype=np.float32)
    values[:, CHANNEL_LOGMEL] = logmel
    values[:, CHANNEL_ONSET] = onset
    values[:, CHANNEL_LOG_RMS] = np.log(np.maximum(rms, RMS_FLOOR))
    values[:, CHANNEL_LOG_F0] = log_f0
    values[:, CHANNEL_VOICED] = voiced
    values[:, CHANNEL_PERIODICITY] = periodicity
    return values, np.arange(count, dtype=np.float64) * HOP_SECONDS


class OfflineAudioEncoder:
    """:func:`offline_features` as an :class:`~.conditioning.AudioEncoder` (``dim`` 85, 10 ms hop)."""

    name: str = NAME
    dim: int = DIM
    hop_seconds: float = HOP_SECONDS

    def encode(self, samples: np.ndarray, sample_rate: int) -> AudioFeatures:
        """Features of one mono clip (any sample rate; resampled to 16 kHz); times are frame centres, s."""
        values, times = offline_features(samples, sample_rate)
        return AudioFeatures(values=values, times=times)

    def __repr__(self) -> str:
        return f"OfflineAudioEncoder(name={self.name!r}, dim={self.dim})"


class Wav2Vec2AudioEncoder:
    """A frozen local wav2vec 2.0 model (``transformers.Wav2Vec2Model``): its last hidden state per frame.

    The directory is checked and its ``config.json`` read on construction (``dim`` = ``hidden_size``, the hop =
    the product of ``conv_stride`` samples); the weights load on the first :meth:`encode`, once.  Input is
    resampled to the feature extractor's rate (16 kHz) and normalised by the feature extractor saved in the
    directory (``preprocessor_config.json``), else to zero mean and unit variance as wav2vec 2.0 expects.
    Output frame ``j`` is centred at ``(j * hop + (R - 1) / 2) / 16000`` s, ``R`` the conv receptive field
    in samples (400 for the standard models, hop 320 = 20 ms).  Clips shorter than ``R`` are zero-padded to
    ``R`` (one frame).
    """

    def __init__(self, path: str | os.PathLike[str] | None) -> None:
        from .conditioning import check_model_dir, directory_fingerprint

        self.path = check_model_dir(path, "wav2vec2", "a wav2vec 2.0 model (config.json + model weights, "
                                    "optionally preprocessor_config.json)")
        config = json.loads((self.path / "config.json").read_text())
        try:
            kernels = [int(k) for k in config["conv_kernel"]]
            strides = [int(s) for s in config["conv_stride"]]
            self.dim = int(config["hidden_size"])
        except (KeyError, TypeError, ValueError) as error:
            raise InputFileError(f"{self.path / 'config.json'} is not a wav2vec 2.0 config (needs conv_kernel, "
                                 f"conv_stride, hidden_size): {error}") from error
        if len(kernels) != len(strides) or not kernels:
            raise InputFileError(f"{self.path / 'config.json'}: conv_kernel and conv_stride differ in length")
        self.hop_samples = int(np.prod(strides))
        self.receptive_field = 1 + int(sum((k - 1) * int(np.prod(strides[:i])) for i, k in enumerate(kernels)))
        self.sample_rate = SAMPLE_RATE
        pre = self.path / "preprocessor_config.json"
        if pre.is_file():
            self.sample_rate = int(json.loads(pre.read_text()).get("sampling_rate", SAMPLE_RATE))
        self.hop_seconds = self.hop_samples / self.sample_rate
        self.name = f"wav2vec2:{self.path.name}:{directory_fingerprint(self.path)[:12]}"
        self._model = None
        self._extractor = None

    def _load(self):
        if self._model is None:
            import torch  # noqa: F401  (transformers needs it; imported here so the module imports without it)
            from transformers import Wav2Vec2FeatureExtractor, Wav2Vec2Model

            from .conditioning import quiet_transformers

            quiet_transformers()
            if (self.path / "preprocessor_config.json").is_file():
                self._extractor = Wav2Vec2FeatureExtractor.from_pretrained(self.path, local_files_only=True)
            model = Wav2Vec2Model.from_pretrained(self.path, local_files_only=True)
            self._model = model.float().eval().requires_grad_(False)
        return self._model

    def encode(self, samples: np.ndarray, sample_rate: int) -> AudioFeatures:
        """Last hidden state ``(N, hidden_size)`` float32 of one mono clip; times are frame centres, s."""
        import torch

        x = as_mono(samples, sample_rate, self.sample_rate)
        model = self._load()
        if self._extractor is not None:
            inputs = self._extractor(x.astype(np.float32), sampling_rate=self.sample_rate, return_tensors="np")
            x = np.asarray(inputs["input_values"], dtype=np.float64)[0]
        else:
            x = (x - x.mean()) / np.sqrt(x.var() + 1e-7)
        if x.size < self.receptive_field:
            x = np.pad(x, (0, self.receptive_field - x.size))
        with torch.inference_mode():
            hidden = model(torch.from_numpy(x.astype(np.float32))[None]).last_hidden_state[0]
        values = hidden.float().numpy().astype(np.float32, copy=True)
        times = (np.arange(values.shape[0]) * self.hop_samples + (self.receptive_field - 1) / 2) / self.sample_rate
        return AudioFeatures(values=values, times=times)

    def __repr__(self) -> str:
        return f"Wav2Vec2AudioEncoder(name={self.name!r}, dim={self.dim}, hop={self.hop_seconds} s)"
