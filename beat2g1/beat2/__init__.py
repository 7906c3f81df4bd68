"""Reading (and writing, in the same format) the BEAT2 English motion-capture dataset.

A take ``{speaker_id}_{name}_{type}_{start}_{end}`` (e.g. ``2_scott_0_1_1``) is three files under
``beat_english_v2.0.0/``:

* ``smplxflame_30/<id>.npz``: SMPL-X poses (rad), root translation (m), shape and FLAME expression
  coefficients at 30 fps (:mod:`beat2g1.beat2.motion`);
* ``wave16k/<id>.wav``: 16 kHz mono audio, IEEE float32 or PCM16 (:mod:`beat2g1.beat2.audio`);
* ``textgrid/<id>.TextGrid``: Montreal Forced Aligner word times in seconds (:mod:`beat2g1.beat2.textgrid`);

and ``train_test_split.csv`` assigns each take to train/val/test/additional (:mod:`beat2g1.beat2.corpus`).
The writers produce files in exactly the real format, so a synthetic corpus exercises the same reader.
Every problem is a :class:`Beat2Error` naming the file, the field, what is wrong and the fix.
"""

from beat2g1.beat2.audio import AUDIO_SAMPLE_RATE, AUDIO_SUBTYPES, Audio, load_audio, save_audio
from beat2g1.beat2.corpus import (
    AUDIO_DIR,
    MOTION_DIR,
    SPLIT_FILE,
    SPLITS,
    TEXTGRID_DIR,
    Beat2Corpus,
    Take,
    TakeFiles,
    discover,
    load_take,
)
from beat2g1.beat2.errors import (
    AudioFileError,
    Beat2Error,
    FrameRateError,
    IntervalOrderError,
    MissingPartnerError,
    MotionFileError,
    NonFiniteFramesError,
    SplitFileError,
    TakeIdError,
    TextGridError,
    WordsBeyondAudioError,
)
from beat2g1.beat2.ids import EMOTIONS, KINDS, LANGUAGES, TAKE_TYPES, TakeId, emotion_of_take
from beat2g1.beat2.motion import MOTION_FPS, MOTION_KEYS, NUM_SMPLX_JOINTS, Beat2Motion, load_motion, save_motion
from beat2g1.beat2.textgrid import SILENCE_TOKENS, Transcript, Word, is_silence, load_words, save_textgrid

__all__ = [
    "AUDIO_DIR",
    "AUDIO_SAMPLE_RATE",
    "AUDIO_SUBTYPES",
    "EMOTIONS",
    "KINDS",
    "LANGUAGES",
    "MOTION_DIR",
    "MOTION_FPS",
    "MOTION_KEYS",
    "NUM_SMPLX_JOINTS",
    "SILENCE_TOKENS",
    "SPLITS",
    "SPLIT_FILE",
    "TAKE_TYPES",
    "TEXTGRID_DIR",
    "Audio",
    "AudioFileError",
    "Beat2Corpus",
    "Beat2Error",
    "Beat2Motion",
    "FrameRateError",
    "IntervalOrderError",
    "MissingPartnerError",
    "MotionFileError",
    "NonFiniteFramesError",
    "SplitFileError",
    "Take",
    "TakeFiles",
    "TakeId",
    "TakeIdError",
    "TextGridError",
    "Transcript",
    "Word",
    "WordsBeyondAudioError",
    "discover",
    "emotion_of_take",
    "is_silence",
    "load_audio",
    "load_motion",
    "load_take",
    "load_words",
    "save_audio",
    "save_motion",
    "save_textgrid",
]
