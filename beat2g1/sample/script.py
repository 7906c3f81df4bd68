"""What the sample speakers say: deterministic sentences with word and phone timings (MFA-style).

Timing model (seconds): a syllable lasts ``syllable_time`` (a speaker's tempo) with +-15 % jitter;
stressed syllables are 35 % longer.  Words inside an utterance follow each other with short gaps
(mostly 0-60 ms, sometimes a 150-350 ms hesitation, always shorter than the segmentation pause);
utterances are separated by pauses of 0.6-1.6 s.  About one utterance in eight is a long run-on
sentence (over 20 s) so that segmentation has to split it at an internal pause.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beat2g1.beat2 import Word

# (word, syllables, index of the stressed syllable or -1 for a function word)
LEXICON: tuple[tuple[str, int, int], ...] = (
    ("the", 1, -1), ("a", 1, -1), ("and", 1, -1), ("to", 1, -1), ("of", 1, -1), ("in", 1, -1), ("that", 1, -1),
    ("it", 1, -1), ("we", 1, -1), ("you", 1, -1), ("is", 1, -1), ("was", 1, -1), ("but", 1, -1), ("so", 1, -1),
    ("really", 2, 0), ("people", 2, 0), ("always", 2, 0), ("morning", 2, 0), ("story", 2, 0), ("problem", 2, 0),
    ("important", 3, 1), ("together", 3, 1), ("remember", 3, 1), ("beautiful", 3, 0), ("family", 3, 0),
    ("music", 2, 0), ("travel", 2, 0), ("city", 2, 0), ("weekend", 2, 0), ("football", 2, 0), ("coffee", 2, 0),
    ("never", 2, 0), ("think", 1, 0), ("know", 1, 0), ("love", 1, 0), ("work", 1, 0), ("home", 1, 0),
    ("friends", 1, 0), ("time", 1, 0), ("great", 1, 0), ("big", 1, 0), ("first", 1, 0), ("last", 1, 0),
    ("decided", 3, 1), ("absolutely", 4, 0), ("experience", 4, 1), ("definitely", 4, 0), ("amazing", 3, 1),
    ("completely", 3, 1), ("different", 3, 0), ("restaurant", 3, 0), ("television", 4, 0), ("mountains", 2, 0),
    ("cooking", 2, 0), ("started", 2, 0), ("learned", 1, 0), ("school", 1, 0), ("children", 2, 0),
)
FUNCTION_WORDS = tuple(w for w in LEXICON if w[2] < 0)
CONTENT_WORDS = tuple(w for w in LEXICON if w[2] >= 0)


@dataclass(frozen=True)
class SpokenWord:
    """A word of the script with its timing and the times of its syllables (seconds)."""

    text: str
    start: float
    end: float
    syllables: tuple[tuple[float, float], ...]
    stressed_syllable: int  # -1: unstressed function word


@dataclass(frozen=True)
class Script:
    words: tuple[SpokenWord, ...]
    duration: float  # of the take's audio, seconds

    def alignment(self) -> tuple[list[Word], list[Word]]:
        """Words tier and phones tier (MFA style: pseudo-phones, an equal share of each syllable)."""
        words = [Word(w.text, w.start, w.end) for w in self.words]
        phones = []
        for w in self.words:
            letters = [c for c in w.text.upper() if c.isalpha()]
            for k, (start, end) in enumerate(w.syllables):
                chunk = letters[k * len(letters) // len(w.syllables):(k + 1) * len(letters) // len(w.syllables)]
                labels = ["".join(chunk[:1]) or "AH", "".join(chunk[1:]) or "AH"]
                mid = start + 0.4 * (end - start)
                phones += [Word(labels[0], start, mid), Word(labels[1] + ("1" if k == w.stressed_syllable else "0"),
                                                              mid, end)]
        return words, phones


def write_script(rng: np.random.Generator, target_duration: float, syllable_time: float) -> Script:
    """Utterances of 4-30 words (sometimes 60+) until ``target_duration`` seconds are filled."""
    words: list[SpokenWord] = []
    clock = float(rng.uniform(0.4, 1.0))  # leading silence
    while clock < target_duration - 3.0:
        length = int(rng.integers(70, 90)) if rng.random() < 0.125 else int(rng.integers(4, 30))
        for index in range(length):
            entry = CONTENT_WORDS[rng.integers(len(CONTENT_WORDS))] if (index % 3 == 2 or rng.random() < 0.3) \
                else FUNCTION_WORDS[rng.integers(len(FUNCTION_WORDS))]
            text, count, stress = entry
            lengths = syllable_time * rng.uniform(0.85, 1.15, count)
            if stress >= 0:
                lengths[stress] *= 1.35
            edges = clock + np.concatenate([[0.0], np.cumsum(lengths)])
            words.append(SpokenWord(text, float(edges[0]), float(edges[-1]),
                                    tuple(zip(edges[:-1].tolist(), edges[1:].tolist(), strict=True)), stress))
            hesitation = rng.random() < 0.08
            clock = float(edges[-1]) + (rng.uniform(0.15, 0.35) if hesitation else rng.uniform(0.0, 0.06))
            if clock > target_duration - 1.0:
                break
        clock += float(rng.uniform(0.6, 1.6))
    duration = max(words[-1].end + float(rng.uniform(0.5, 1.0)), target_duration) if words else target_duration
    return Script(tuple(words), round(duration * 16000) / 16000)
