"""Speech-like audio for the sample corpus: a source-filter "formant" voice, 16 kHz mono.

Each syllable is a consonant burst (high-passed noise, 25-60 ms) followed by a voiced vowel: a glottal
pulse train at the speaker's pitch ``f0`` (declining over the utterance, raised by 25 % and 6 dB
louder on stressed syllables) filtered by three formant resonators of one of five vowels.  Pauses
carry a -60 dB noise floor.  The result has real onsets, pitch and spectral structure, so onset
detection and audio encoders see speech-like input; it is not intelligible speech.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from beat2g1.sample.script import Script

SAMPLE_RATE = 16000
# Formant frequencies (Hz) of five vowels, for an adult male vocal tract (Peterson & Barney 1952 means).
VOWELS = ((730.0, 1090.0, 2440.0), (270.0, 2290.0, 3010.0), (300.0, 870.0, 2240.0), (530.0, 1840.0, 2480.0),
          (570.0, 840.0, 2410.0))
BANDWIDTHS = (90.0, 110.0, 170.0)


@dataclass(frozen=True)
class Voice:
    f0: float             # Hz, pitch at the start of an utterance
    formant_scale: float  # 1.0 adult male, ~1.15 adult female
    level: float = 0.25   # peak amplitude of a stressed vowel


def _resonator(signal: np.ndarray, frequency: float, bandwidth: float) -> np.ndarray:
    """Two-pole resonator (Klatt 1980) with unit gain at DC."""
    r = np.exp(-np.pi * bandwidth / SAMPLE_RATE)
    a1, a2 = 2 * r * np.cos(2 * np.pi * frequency / SAMPLE_RATE), -r * r
    return lfilter([1.0 - a1 - a2], [1.0, -a1, -a2], signal)


def synthesize(script: Script, voice: Voice, rng: np.random.Generator) -> np.ndarray:
    """``(round(duration * 16000),)`` float32 samples in [-1, 1]."""
    audio = rng.normal(0.0, 1e-3 * voice.level, round(script.duration * SAMPLE_RATE))
    utterance_start = script.words[0].start if script.words else 0.0
    previous_end = -np.inf
    for word in script.words:
        if word.start - previous_end > 0.5:
            utterance_start = word.start
        previous_end = word.end
        for k, (start, end) in enumerate(word.syllables):
            stressed = k == word.stressed_syllable
            i0, i1 = round(start * SAMPLE_RATE), min(round(end * SAMPLE_RATE), audio.size)
            burst = min(int(rng.uniform(0.025, 0.06) * SAMPLE_RATE), (i1 - i0) // 3)
            noise = np.diff(rng.normal(0.0, 1.0, burst + 1)) * np.hanning(burst) * 0.2 * voice.level
            audio[i0:i0 + burst] += noise
            v0, n = i0 + burst, i1 - i0 - burst
            if n <= 0:
                continue
            t = np.arange(n) / SAMPLE_RATE
            decline = 1.0 - 0.15 * min((start - utterance_start) / 4.0, 1.0)
            f0 = voice.f0 * decline * (1.25 if stressed else 1.0) * (1.0 + 0.06 * np.sin(2 * np.pi * 3.0 * t))
            phase = np.cumsum(f0) / SAMPLE_RATE
            open_phase = np.clip(np.mod(phase, 1.0) / 0.6, 0.0, 1.0)
            source = np.diff(np.sin(np.pi * open_phase) ** 2, prepend=0.0)
            vowel = VOWELS[rng.integers(len(VOWELS))]
            voiced = sum(_resonator(source, f * voice.formant_scale, b) * g
                         for f, b, g in zip(vowel, BANDWIDTHS, (1.0, 0.5, 0.25), strict=True))
            attack, release = min(int(0.015 * SAMPLE_RATE), n // 2), min(int(0.04 * SAMPLE_RATE), n // 2)
            envelope = np.ones(n)
            envelope[:attack] = np.linspace(0.0, 1.0, attack)
            envelope[n - release:] = np.linspace(1.0, 0.0, release)
            peak = np.abs(voiced).max()
            if peak > 0:
                gain = voice.level * (1.0 if stressed else 0.5)
                audio[v0:i1] += voiced / peak * envelope * gain
    return np.clip(audio, -1.0, 1.0).astype(np.float32)
