"""One dataset row per kept clip: the in-memory :class:`DatasetClip` and its Arrow/Parquet schema.

=================  ==========================================  =============================================
column             Arrow type                                  meaning (units)
=================  ==========================================  =============================================
clip_id            string                                      ``<take>_<index>``, unique, sort key of shards
speaker            string                                      BEAT2 speaker name
take               string                                      BEAT2 take id the clip was cut from
emotion            string                                      BEAT2 emotion label of the take
split              string                                      dataset split (e.g. ``train``, ``val``)
start_frame        int64                                       first source frame of the take (30 fps)
end_frame          int64                                       end (exclusive) source frame of the take
fps                float64                                     frames per second of the motion columns
num_frames         int32                                       T, so that totals need no motion decoding
transcript         string                                      the words joined by single spaces
words              list<struct<text, start, end>>              aligned words, seconds from the clip onset
audio              struct<bytes: binary, path: string>         16 kHz mono FLAC (16-bit) and ``<clip_id>.flac``,
                                                               Hugging Face's ``Audio`` layout, see below
frames39           list<fixed_size_list<float32, 39>>          ``(T, 39)`` frames of eq. (2), raw (not normalised)
root_pos           list<fixed_size_list<float64, 3>>           ``(T, 3)`` pelvis position, metres
root_quat_wxyz     list<fixed_size_list<float64, 4>>           ``(T, 4)`` unit pelvis orientation
qpos               list<fixed_size_list<float64, 36>>          ``(T, 36)`` MuJoCo qpos ``[root_pos, quat, q]``
foot_contacts      list<fixed_size_list<uint8, 4>> (nullable)  ``(T, 4)`` the subject's foot contacts, 1 = planted:
                                                               left heel, left toe, right heel, right toe
                                                               (:mod:`beat2g1.retarget.contacts`); null: unknown
filter_stats       string (JSON, sorted keys)                  per-clip filter statistics
provenance         string (JSON, sorted keys)                  per-clip provenance (inputs, stage versions)
=================  ==========================================  =============================================

``root_pos`` and ``root_quat_wxyz`` repeat the first seven columns of ``qpos`` so that plain Parquet readers
(pandas, duckdb, ``datasets``) get the root trajectory without slicing; :func:`clips_from_batch` checks that
they agree.

The ``audio`` column has the layout of the Hugging Face ``datasets`` ``Audio`` feature, and the schema metadata
``huggingface`` declares it (:data:`HF_FEATURES`: ``Audio(sampling_rate=16000)``), so ``datasets.load_dataset(
"parquet", data_files=...)`` gives an audio column; every other column's feature follows from its Arrow type.

Stored precision is the in-memory precision: a :class:`DatasetClip` holds ``frames39`` as float32 and its audio
on the 16-bit grid (``k / 32768``), so a clip read back equals the clip written, bit for bit.  The FLAC bytes
are deterministic (libsndfile writes no time stamp into FLAC), so equal audio gives equal shard bytes.
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pyarrow as pa
import soundfile

from beat2g1.arrays import UNIT_QUATERNION_TOLERANCE, as_frames
from beat2g1.beat2 import AUDIO_SAMPLE_RATE, Audio, Word
from beat2g1.errors import InputFileError
from beat2g1.motion import FEATURE_NAMES, FPS, NUM_FEATURES
from beat2g1.robot import NUM_JOINTS


class DatasetError(InputFileError):
    """A dataset folder, manifest or shard that cannot be read as a beat2g1 dataset (missing, corrupt, of another
    version), or a selection it does not have; the message names the file and the fix."""

#: Version of the row layout; stored in every shard's schema metadata and in the manifest (3: ``audio`` in the
#: Hugging Face ``Audio`` layout, ``struct<bytes, path>``; 2 was the FLAC bytes alone).
SCHEMA_VERSION = 3
QPOS_WIDTH = 7 + NUM_JOINTS
#: Columns of ``foot_contacts``: left heel, left toe, right heel, right toe.
FOOT_CONTACT_POINTS = 4
#: Full scale of the 16-bit audio grid: a sample ``x`` is stored as ``clip(round(x * 32768), -32768, 32767)``.
AUDIO_FULL_SCALE = 32768

_WORD = pa.struct([("text", pa.string()), ("start", pa.float64()), ("end", pa.float64())])
#: The Hugging Face ``Audio`` feature's storage: encoded bytes and a file name (its suffix names the codec).
_AUDIO = pa.struct([("bytes", pa.binary()), ("path", pa.string())])
#: ``datasets`` features declared in the schema metadata (the ``huggingface`` key, as ``datasets`` writes it).
HF_FEATURES = {"audio": {"_type": "Audio", "sampling_rate": AUDIO_SAMPLE_RATE}}


def _matrix_type(value_type: pa.DataType, width: int) -> pa.DataType:
    return pa.list_(pa.list_(value_type, width))


SCHEMA = pa.schema(
    [
        pa.field("clip_id", pa.string(), nullable=False),
        pa.field("speaker", pa.string(), nullable=False),
        pa.field("take", pa.string(), nullable=False),
        pa.field("emotion", pa.string(), nullable=False),
        pa.field("split", pa.string(), nullable=False),
        pa.field("start_frame", pa.int64(), nullable=False),
        pa.field("end_frame", pa.int64(), nullable=False),
        pa.field("fps", pa.float64(), nullable=False),
        pa.field("num_frames", pa.int32(), nullable=False),
        pa.field("transcript", pa.string(), nullable=False),
        pa.field("words", pa.list_(_WORD), nullable=False),
        # Nullable in Arrow only to equal the Audio feature's field; a null row is refused on reading.
        pa.field("audio", _AUDIO, nullable=True),
        pa.field("frames39", _matrix_type(pa.float32(), NUM_FEATURES), nullable=False),
        pa.field("root_pos", _matrix_type(pa.float64(), 3), nullable=False),
        pa.field("root_quat_wxyz", _matrix_type(pa.float64(), 4), nullable=False),
        pa.field("qpos", _matrix_type(pa.float64(), QPOS_WIDTH), nullable=False),
        pa.field("foot_contacts", _matrix_type(pa.uint8(), FOOT_CONTACT_POINTS), nullable=True),
        pa.field("filter_stats", pa.string(), nullable=False),
        pa.field("provenance", pa.string(), nullable=False),
    ],
    metadata={
        "beat2g1.schema_version": str(SCHEMA_VERSION),
        "beat2g1.frames39.features": json.dumps(list(FEATURE_NAMES)),
        "beat2g1.audio": f"FLAC, mono, {AUDIO_SAMPLE_RATE} Hz, PCM_16",
        "huggingface": json.dumps({"info": {"features": HF_FEATURES}}),
    },
)
#: String columns that repeat across rows; Parquet dictionary-encodes these only.
DICTIONARY_COLUMNS = ("speaker", "take", "emotion", "split")


def canonical_json(name: str, value: Mapping) -> str:
    """``value`` as compact JSON with sorted keys (deterministic bytes).

    Raises:
        ValueError: ``value`` is not a mapping or holds something JSON cannot represent (NaN/inf included);
            the message names the field ``name``.
    """
    if not isinstance(value, Mapping):
        raise ValueError(f"{name}: expected a mapping (a JSON object), got {type(value).__name__}")
    try:
        return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: not JSON-serialisable ({error}); use str/int/float/bool/None, lists and dicts "
                         "with string keys, and finite floats") from error


def quantize_audio(samples: np.ndarray) -> np.ndarray:
    """``(N,)`` samples in [-1, 1] -> float32 on the stored 16-bit grid (idempotent).

    Raises:
        ValueError: not a non-empty 1-D array of finite samples within [-1, 1].
    """
    samples = np.asarray(samples)
    if samples.ndim != 1 or samples.size == 0 or samples.dtype.kind not in "fiu":
        raise ValueError(f"audio.samples: expected a non-empty numeric array of shape (N,), got dtype {samples.dtype} "
                         f"shape {samples.shape}")
    samples = samples.astype(np.float64)
    if not (np.isfinite(samples).all() and np.abs(samples).max() <= 1.0):
        raise ValueError("audio.samples: values must be finite and within [-1, 1]; normalise or clip them first")
    return (_to_pcm16(samples).astype(np.float32) / np.float32(AUDIO_FULL_SCALE)).astype(np.float32)


def _to_pcm16(samples: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(np.asarray(samples, dtype=np.float64) * AUDIO_FULL_SCALE), -32768, 32767).astype(np.int16)


def encode_flac(audio: Audio) -> bytes:
    """16-bit mono FLAC bytes of ``audio`` (samples are quantised as by :func:`quantize_audio`)."""
    buffer = io.BytesIO()
    soundfile.write(buffer, _to_pcm16(quantize_audio(audio.samples)), int(audio.sample_rate), format="FLAC",
                    subtype="PCM_16")
    return buffer.getvalue()


def decode_flac(data: bytes, source: str = "audio") -> Audio:
    """FLAC bytes written by :func:`encode_flac` -> :class:`Audio` (float32 on the 16-bit grid).

    Raises:
        ValueError: the bytes are not a mono FLAC stream; ``source`` names the row.
    """
    try:
        samples, rate = soundfile.read(io.BytesIO(data), dtype="int16", always_2d=True)
    except (soundfile.SoundFileError, RuntimeError, ValueError) as error:
        raise DatasetError(f"{source}: column 'audio' is not a readable FLAC stream ({error}); rebuild the shard") \
            from error
    if samples.shape[1] != 1:
        raise DatasetError(f"{source}: column 'audio' has {samples.shape[1]} channels, expected 1; rebuild the shard")
    pcm = np.ascontiguousarray(samples[:, 0])
    return Audio(samples=(pcm.astype(np.float32) / np.float32(AUDIO_FULL_SCALE)).astype(np.float32),
                 sample_rate=int(rate))


@dataclass(frozen=True, eq=False)
class DatasetClip:
    """One kept clip, as stored in a shard row (see the module docstring for the columns).

    Construction converts to the stored precision, so ``clips_from_batch(to_record_batch([c]))[0]`` equals
    ``c`` exactly (compare with :meth:`same_as`; ``==`` is identity because of the arrays).

    Attributes:
        clip_id, speaker, take, emotion, split: identifiers and labels (non-empty strings).
        start_frame, end_frame: source frame range ``[start, end)`` in the take, at 30 fps.
        transcript: the words joined by spaces (given explicitly: it may keep text the words drop).
        words: aligned words, seconds from the clip onset.
        audio: mono recording at 16 kHz; samples are quantised to the 16-bit grid (float32).
        frames39: ``(T, 39)`` raw 39-D frames (:func:`beat2g1.motion.encode`), float32.
        qpos: ``(T, 36)`` MuJoCo configuration ``[root_pos (m), root_quat_wxyz, q (rad)]``, float64.
        filter_stats: per-clip filter statistics (JSON object; normalised through JSON on construction).
        provenance: per-clip provenance (JSON object; normalised through JSON on construction).
        fps: frames per second of ``frames39`` and ``qpos``.
        foot_contacts: ``(T, 4)`` bool, the subject's foot contacts (left heel, left toe, right heel, right toe),
            or None when unknown.
    """

    clip_id: str
    speaker: str
    take: str
    emotion: str
    split: str
    start_frame: int
    end_frame: int
    transcript: str
    words: tuple[Word, ...]
    audio: Audio
    frames39: np.ndarray
    qpos: np.ndarray
    filter_stats: Mapping = field(default_factory=dict)
    provenance: Mapping = field(default_factory=dict)
    fps: float = FPS
    foot_contacts: np.ndarray | None = None

    def __post_init__(self) -> None:
        where = f"clip {self.clip_id!r}"
        for name in ("clip_id", "speaker", "take", "emotion", "split"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise ValueError(f"{where}: field {name!r} must be a non-empty string, got {value!r}")
        if not isinstance(self.transcript, str):
            raise ValueError(f"{where}: field 'transcript' must be a string, got {type(self.transcript).__name__}")
        start, end = int(self.start_frame), int(self.end_frame)
        if not 0 <= start < end:
            raise ValueError(f"{where}: fields start_frame/end_frame must satisfy 0 <= start < end, got {start}, {end}")
        object.__setattr__(self, "start_frame", start)
        object.__setattr__(self, "end_frame", end)
        fps = float(self.fps)
        if not (np.isfinite(fps) and fps > 0):
            raise ValueError(f"{where}: field 'fps' must be a positive number of frames per second, got {self.fps}")
        object.__setattr__(self, "fps", fps)
        words = tuple(Word(str(w.text), float(w.start), float(w.end)) for w in self.words)
        for index, word in enumerate(words):
            if not (np.isfinite(word.start) and np.isfinite(word.end) and word.start <= word.end):
                raise ValueError(f"{where}: words[{index}] ({word.text!r}) needs finite start <= end seconds, got "
                                 f"{word.start}, {word.end}")
        object.__setattr__(self, "words", words)
        if int(self.audio.sample_rate) != AUDIO_SAMPLE_RATE:
            raise ValueError(f"{where}: field 'audio' is {self.audio.sample_rate} Hz, expected {AUDIO_SAMPLE_RATE} Hz; "
                             "resample it before building the dataset")
        try:
            samples = quantize_audio(self.audio.samples)
        except ValueError as error:
            raise ValueError(f"{where}: {error}") from error
        object.__setattr__(self, "audio", Audio(samples=samples, sample_rate=AUDIO_SAMPLE_RATE))
        frames = as_frames(f"{where}: frames39", self.frames39, NUM_FEATURES).astype(np.float32)
        if not np.isfinite(frames).all():
            raise ValueError(f"{where}: frames39 overflows float32 (|value| > 3.4e38)")
        object.__setattr__(self, "frames39", frames)
        qpos = as_frames(f"{where}: qpos", self.qpos, QPOS_WIDTH, frames=frames.shape[0])
        norm = np.linalg.norm(qpos[:, 3:7], axis=1)
        off = np.abs(norm - 1.0) > UNIT_QUATERNION_TOLERANCE
        if off.any():
            first = int(np.flatnonzero(off)[0])
            raise ValueError(f"{where}: qpos[:, 3:7] must be unit quaternions (w, x, y, z); frame {first} has norm "
                             f"{norm[first]:.6g}")
        object.__setattr__(self, "qpos", qpos)
        if self.foot_contacts is not None:
            contacts = as_frames(f"{where}: foot_contacts", np.asarray(self.foot_contacts, dtype=np.float64),
                                 FOOT_CONTACT_POINTS, frames=frames.shape[0])
            object.__setattr__(self, "foot_contacts", contacts != 0)
        for name in ("filter_stats", "provenance"):
            object.__setattr__(self, name, json.loads(canonical_json(f"{where}: {name}", getattr(self, name))))

    @property
    def num_frames(self) -> int:
        """T, the number of motion frames."""
        return int(self.frames39.shape[0])

    @property
    def duration(self) -> float:
        """Motion length in seconds, ``T / fps``."""
        return self.num_frames / self.fps

    @property
    def root_pos(self) -> np.ndarray:
        """``(T, 3)`` pelvis position, metres (a view of ``qpos``)."""
        return self.qpos[:, 0:3]

    @property
    def root_quat_wxyz(self) -> np.ndarray:
        """``(T, 4)`` unit pelvis orientation (a view of ``qpos``)."""
        return self.qpos[:, 3:7]

    @property
    def q(self) -> np.ndarray:
        """``(T, 29)`` joint angles in rad, official G1 order (a view of ``qpos``)."""
        return self.qpos[:, 7:]

    def same_as(self, other: DatasetClip) -> bool:
        """True when every field of ``other`` is equal, arrays bit for bit."""
        scalars = ("clip_id", "speaker", "take", "emotion", "split", "start_frame", "end_frame", "transcript",
                   "words", "filter_stats", "provenance", "fps")
        return (
            isinstance(other, DatasetClip)
            and all(getattr(self, n) == getattr(other, n) for n in scalars)
            and self.audio.sample_rate == other.audio.sample_rate
            and all(np.array_equal(getattr(self, n), getattr(other, n)) and getattr(self, n).dtype
                    == getattr(other, n).dtype for n in ("frames39", "qpos"))
            and np.array_equal(self.audio.samples, other.audio.samples)
            and ((self.foot_contacts is None and other.foot_contacts is None)
                 or (self.foot_contacts is not None and other.foot_contacts is not None
                     and np.array_equal(self.foot_contacts, other.foot_contacts)))
        )


def _matrix_array(blocks: Sequence[np.ndarray], value_type: pa.DataType, width: int) -> pa.Array:
    lengths = np.array([b.shape[0] for b in blocks], dtype=np.int32)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32)
    flat = np.concatenate([np.ascontiguousarray(b).reshape(-1) for b in blocks]) if blocks else np.zeros(0)
    rows = pa.FixedSizeListArray.from_arrays(pa.array(flat, type=value_type), width)
    return pa.ListArray.from_arrays(pa.array(offsets), rows)


def _optional_matrix_array(blocks: Sequence[np.ndarray | None], value_type: pa.DataType, width: int) -> pa.Array:
    """Like :func:`_matrix_array`, with a null row where a block is None."""
    present = [b if b is not None else np.zeros((0, width)) for b in blocks]
    dense = _matrix_array([b.astype(value_type.to_pandas_dtype()) for b in present], value_type, width)
    if all(b is not None for b in blocks):
        return dense
    mask = pa.array([b is None for b in blocks])
    return pa.ListArray.from_arrays(dense.offsets, dense.values, type=dense.type, mask=mask)


def to_record_batch(clips: Sequence[DatasetClip]) -> pa.RecordBatch:
    """Rows of ``clips``, in the given order, as a record batch with :data:`SCHEMA`."""
    words = [[{"text": w.text, "start": w.start, "end": w.end} for w in c.words] for c in clips]
    columns = {
        "clip_id": pa.array([c.clip_id for c in clips], pa.string()),
        "speaker": pa.array([c.speaker for c in clips], pa.string()),
        "take": pa.array([c.take for c in clips], pa.string()),
        "emotion": pa.array([c.emotion for c in clips], pa.string()),
        "split": pa.array([c.split for c in clips], pa.string()),
        "start_frame": pa.array([c.start_frame for c in clips], pa.int64()),
        "end_frame": pa.array([c.end_frame for c in clips], pa.int64()),
        "fps": pa.array([c.fps for c in clips], pa.float64()),
        "num_frames": pa.array([c.num_frames for c in clips], pa.int32()),
        "transcript": pa.array([c.transcript for c in clips], pa.string()),
        "words": pa.array(words, pa.list_(_WORD)),
        "audio": pa.array([{"bytes": encode_flac(c.audio), "path": f"{c.clip_id}.flac"} for c in clips], _AUDIO),
        "frames39": _matrix_array([c.frames39 for c in clips], pa.float32(), NUM_FEATURES),
        "root_pos": _matrix_array([c.root_pos for c in clips], pa.float64(), 3),
        "root_quat_wxyz": _matrix_array([c.root_quat_wxyz for c in clips], pa.float64(), 4),
        "qpos": _matrix_array([c.qpos for c in clips], pa.float64(), QPOS_WIDTH),
        "foot_contacts": _optional_matrix_array([c.foot_contacts for c in clips], pa.uint8(), FOOT_CONTACT_POINTS),
        "filter_stats": pa.array([canonical_json("filter_stats", c.filter_stats) for c in clips], pa.string()),
        "provenance": pa.array([canonical_json("provenance", c.provenance) for c in clips], pa.string()),
    }
    return pa.RecordBatch.from_arrays(list(columns.values()), schema=SCHEMA)


def matrix_rows(column: pa.Array, width: int, source: str, name: str) -> list[np.ndarray]:
    """A ``list<fixed_size_list<_, width>>`` column -> one ``(T_i, width)`` numpy view per row (no copy)."""
    if column.null_count:
        raise DatasetError(f"{source}: column {name!r} has {column.null_count} null rows; rebuild the shard")
    offsets = column.offsets.to_numpy()
    offsets = offsets - offsets[0]
    flat = column.flatten().flatten().to_numpy(zero_copy_only=False)
    if flat.size != offsets[-1] * width:
        raise DatasetError(f"{source}: column {name!r} has null frames or values; rebuild the shard")
    matrix = flat.reshape(-1, width)
    return [matrix[offsets[i]:offsets[i + 1]] for i in range(len(column))]


def clips_from_batch(batch: pa.RecordBatch | pa.Table, source: str = "record batch") -> list[DatasetClip]:
    """Rows of a batch (or table) with :data:`SCHEMA` -> clips, in row order.

    Raises:
        ValueError: a column is missing or has the wrong type, a value is null or malformed, or ``root_pos`` /
            ``root_quat_wxyz`` disagree with ``qpos``; ``source`` (e.g. the shard path) starts the message.
    """
    if isinstance(batch, pa.Table):
        return [clip for part in batch.combine_chunks().to_batches() for clip in clips_from_batch(part, source)]
    for expected in SCHEMA:
        if expected.name not in batch.schema.names:
            raise DatasetError(f"{source}: missing column {expected.name!r}; this is not a beat2g1 dataset shard of "
                               f"schema version {SCHEMA_VERSION}")
        actual = batch.schema.field(expected.name).type
        if actual != expected.type:
            raise DatasetError(f"{source}: column {expected.name!r} has type {actual}, expected {expected.type}")
    col = {name: batch.column(name) for name in SCHEMA.names}
    for name in SCHEMA.names:
        if col[name].null_count and (not SCHEMA.field(name).nullable or name == "audio"):
            raise DatasetError(f"{source}: column {name!r} has {col[name].null_count} null rows; rebuild the shard")
    frames = matrix_rows(col["frames39"], NUM_FEATURES, source, "frames39")
    qpos = matrix_rows(col["qpos"], QPOS_WIDTH, source, "qpos")
    root_pos = matrix_rows(col["root_pos"], 3, source, "root_pos")
    root_quat = matrix_rows(col["root_quat_wxyz"], 4, source, "root_quat_wxyz")
    contacts = col["foot_contacts"]
    if contacts.null_count == 0:
        foot_contacts = matrix_rows(contacts, FOOT_CONTACT_POINTS, source, "foot_contacts")
    else:  # clips without contact labels (null rows) beside labelled ones
        foot_contacts = [None if contacts[i].as_py() is None else np.array(contacts[i].as_py(), dtype=np.uint8)
                         for i in range(len(contacts))]
    word_offsets = col["words"].offsets.to_numpy()
    word_offsets = word_offsets - word_offsets[0]
    text, start, end = col["words"].flatten().flatten()
    text, start, end = text.to_pylist(), start.to_numpy(zero_copy_only=False), end.to_numpy(zero_copy_only=False)
    scalars = {name: col[name].to_pylist() for name in (
        "clip_id", "speaker", "take", "emotion", "split", "start_frame", "end_frame", "fps", "num_frames",
        "transcript", "filter_stats", "provenance")}
    flac = col["audio"].field("bytes")
    clips = []
    for i in range(batch.num_rows):
        clip_id = scalars["clip_id"][i]
        where = f"{source}: clip {clip_id!r}"
        if not (np.array_equal(root_pos[i], qpos[i][:, 0:3]) and np.array_equal(root_quat[i], qpos[i][:, 3:7])):
            raise DatasetError(f"{where}: columns 'root_pos'/'root_quat_wxyz' disagree with qpos[:, :7]; rebuild the "
                               "shard")
        if scalars["num_frames"][i] != frames[i].shape[0]:
            raise DatasetError(f"{where}: column 'num_frames' is {scalars['num_frames'][i]} but frames39 has "
                               f"{frames[i].shape[0]} frames; rebuild the shard")
        try:
            stats, provenance = (json.loads(scalars[n][i]) for n in ("filter_stats", "provenance"))
        except json.JSONDecodeError as error:
            raise DatasetError(f"{where}: column 'filter_stats' or 'provenance' is not JSON ({error})") from error
        lo, hi = word_offsets[i], word_offsets[i + 1]
        clips.append(DatasetClip(
            clip_id=clip_id, speaker=scalars["speaker"][i], take=scalars["take"][i],
            emotion=scalars["emotion"][i], split=scalars["split"][i], start_frame=scalars["start_frame"][i],
            end_frame=scalars["end_frame"][i], transcript=scalars["transcript"][i],
            words=tuple(Word(text[k], float(start[k]), float(end[k])) for k in range(lo, hi)),
            audio=decode_flac(flac[i].as_py(), where), frames39=frames[i], qpos=qpos[i],
            filter_stats=stats, provenance=provenance, fps=scalars["fps"][i], foot_contacts=foot_contacts[i],
        ))
    return clips
