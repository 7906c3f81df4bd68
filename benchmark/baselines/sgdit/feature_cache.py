"""On-disk per-clip cache of SGDiT's acoustic features and transcript tokens.

Layout: ``root/<sha256(audio encoder name)[:16]>/<sha256(text encoder name)[:16]>/<clip_id>.npz``, each
directory level also holding ``encoder.json`` with the full encoder name (for people; lookups use the hash).
A file stores the features, the encoder names and a content key (sha256 of the clip's audio samples and rate,
transcript and word texts and times), so a clip whose audio or words changed is recomputed; files are written
atomically (temporary file + ``os.replace``) and read with ``allow_pickle=False``.  A missing, unreadable or
stale file is (re)computed and rewritten.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from beat2g1.atomic import atomic_path

from .conditioning import AudioEncoder, AudioFeatures, TextEncoder, TextTokens

FORMAT_VERSION = 1


def name_hash(name: str) -> str:
    """The 16-hex-digit directory name of an encoder name."""
    return hashlib.sha256(name.encode()).hexdigest()[:16]


def clip_key(clip: Any) -> str:
    """Hex sha256 of what the features depend on: audio samples + rate, transcript, word texts and times."""
    digest = hashlib.sha256()
    samples = np.ascontiguousarray(clip.audio.samples, dtype="<f4")
    digest.update(f"v{FORMAT_VERSION}\0{int(clip.audio.sample_rate)}\0{samples.size}\0".encode())
    digest.update(samples.tobytes())
    digest.update(clip.transcript.encode() + b"\0")
    for word in clip.words:
        digest.update(f"{word.text}\0{float(word.start)!r}\0{float(word.end)!r}\0".encode())
    return digest.hexdigest()


class FeatureCache:
    """Compute-once acoustic features and transcript tokens per clip.

    Args:
        root: cache directory (created on demand).
        audio_encoder, text_encoder: the encoders; their ``name`` picks the subdirectory.
    """

    def __init__(self, root: str | os.PathLike[str], audio_encoder: AudioEncoder, text_encoder: TextEncoder) -> None:
        self.root = Path(root)
        self.audio_encoder = audio_encoder
        self.text_encoder = text_encoder
        self.directory = self.root / name_hash(audio_encoder.name) / name_hash(text_encoder.name)
        self._named = False

    def path(self, clip_id: str) -> Path:
        """The cache file of ``clip_id``.

        Raises:
            ValueError: a clip id that is not a plain file name.
        """
        if not isinstance(clip_id, str) or not clip_id or clip_id in (".", "..") or "/" in clip_id \
                or "\\" in clip_id or "\0" in clip_id:
            raise ValueError(f"clip id {clip_id!r} cannot name a cache file (empty, or holds a path separator)")
        return self.directory / f"{clip_id}.npz"

    def _write_names(self) -> None:
        if self._named:
            return
        notes = ((self.directory.parent, self.audio_encoder.name), (self.directory, self.text_encoder.name))
        for folder, name in notes:
            note = folder / "encoder.json"
            text = json.dumps({"name": name}) + "\n"
            if not note.is_file() or note.read_text() != text:
                with atomic_path(note) as tmp:
                    tmp.write_text(text)
        self._named = True

    def _load(self, file: Path, key: str) -> tuple[AudioFeatures, TextTokens] | None:
        try:
            with np.load(file, allow_pickle=False) as data:
                if (int(data["format"]) != FORMAT_VERSION or str(data["key"]) != key
                        or str(data["audio_name"]) != self.audio_encoder.name
                        or str(data["text_name"]) != self.text_encoder.name):
                    return None
                audio = AudioFeatures(values=data["audio_values"], times=data["audio_times"])
                text = TextTokens(embeddings=data["text_embeddings"], intervals=data["text_intervals"],
                                  tokens=tuple(str(t) for t in data["text_tokens"]))
        except (OSError, KeyError, ValueError, zipfile.BadZipFile, EOFError):
            return None
        if audio.dim != self.audio_encoder.dim or text.embeddings.shape[1] != self.text_encoder.dim:
            return None
        return audio, text

    def get(self, clip: Any) -> tuple[AudioFeatures, TextTokens]:
        """The clip's ``(AudioFeatures, TextTokens)``, from the cache when its file is current, else computed and saved.

        Args:
            clip: a :class:`beat2g1.dataset.DatasetClip` (anything with ``clip_id``, ``audio.samples``,
                ``audio.sample_rate``, ``transcript`` and ``words``).
        """
        file = self.path(clip.clip_id)
        key = clip_key(clip)
        if file.is_file():
            cached = self._load(file, key)
            if cached is not None:
                return cached
        audio = self.audio_encoder.encode(clip.audio.samples, int(clip.audio.sample_rate))
        text = self.text_encoder.encode(clip.transcript, clip.words)
        self._write_names()
        tokens = np.array(text.tokens, dtype=str) if text.tokens else np.zeros(0, dtype="<U1")
        with atomic_path(file) as tmp, open(tmp, "wb") as handle:
            np.savez(handle, format=np.int64(FORMAT_VERSION), key=np.str_(key),
                     audio_name=np.str_(self.audio_encoder.name), text_name=np.str_(self.text_encoder.name),
                     audio_values=audio.values, audio_times=audio.times, text_embeddings=text.embeddings,
                     text_intervals=text.intervals, text_tokens=tokens)
        return audio, text

    def __repr__(self) -> str:
        return f"FeatureCache({str(self.root)!r}, audio={self.audio_encoder.name!r}, text={self.text_encoder.name!r})"
