"""Finding the takes of a BEAT2 language folder and loading them.

``beat_<lang>_v2.0.0/`` holds ``smplxflame_30/<id>.npz``, ``wave16k/<id>.wav`` and ``textgrid/<id>.TextGrid``
for each take, plus ``train_test_split.csv`` (columns ``id,type``, type one of :data:`SPLITS`).
:func:`discover` pairs the three files by stem and collects problems instead of raising them, so one bad file
does not hide the rest of the corpus; :func:`load_take` reads and cross-checks one take.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

from beat2g1.beat2.audio import Audio, load_audio
from beat2g1.beat2.errors import Beat2Error, MissingPartnerError, SplitFileError, TakeIdError
from beat2g1.beat2.ids import TakeId
from beat2g1.beat2.motion import Beat2Motion, load_motion
from beat2g1.beat2.textgrid import Transcript, load_words

SPLIT_FILE = "train_test_split.csv"
SPLITS = ("train", "val", "test", "additional")
MOTION_DIR, AUDIO_DIR, TEXTGRID_DIR = "smplxflame_30", "wave16k", "textgrid"
# (folder, file suffix compared case-insensitively) of each member of a take's triple, in TakeFiles order.
PARTNERS = ((MOTION_DIR, ".npz"), (AUDIO_DIR, ".wav"), (TEXTGRID_DIR, ".textgrid"))
ENGLISH_FOLDER = "beat_english_v2.0.0"
_LANGUAGE_FOLDER_GLOB = "beat_*_v2.0.0"
_DOWNLOAD = (f"download BEAT2 (huggingface-cli download H-Liu1997/BEAT2 --repo-type dataset) and pass its "
             f"{ENGLISH_FOLDER} folder")


@dataclass(frozen=True)
class TakeFiles:
    """The three files of one take.

    Attributes:
        take_id: the parsed stem.
        motion, audio, textgrid: paths of the ``.npz``, ``.wav`` and ``.TextGrid``.
        split: ``train``/``val``/``test``/``additional`` from the split CSV; ``None`` if the take is not listed.
    """

    take_id: TakeId
    motion: Path
    audio: Path
    textgrid: Path
    split: str | None


@dataclass(frozen=True)
class Beat2Corpus:
    """The takes found under one BEAT2 language folder.

    Attributes:
        root: the ``beat_<lang>_v2.0.0`` folder.
        takes: complete triples, sorted by :class:`TakeId`.
        problems: :class:`MissingPartnerError` for each incomplete triple and :class:`TakeIdError` for each
            unparsable stem, collected rather than raised.
        splits: take id -> split type from the CSV (``{}`` when there is no CSV).
    """

    root: Path
    takes: tuple[TakeFiles, ...]
    problems: tuple[Beat2Error, ...]
    splits: dict[str, str]


@dataclass(frozen=True)
class Take:
    """One loaded take: its files, motion, audio and words."""

    files: TakeFiles
    motion: Beat2Motion
    audio: Audio
    transcript: Transcript


def _language_folder(root: Path) -> Path:
    """``root`` itself when it holds ``smplxflame_30/``, else its single (or English) ``beat_*_v2.0.0`` child."""
    if not root.is_dir():
        raise Beat2Error(root, "root", "folder does not exist", _DOWNLOAD)
    if (root / MOTION_DIR).is_dir():
        return root
    children = sorted(child for child in root.glob(_LANGUAGE_FOLDER_GLOB) if child.is_dir())
    if len(children) > 1:
        english = root / ENGLISH_FOLDER
        if english not in children:
            names = ", ".join(child.name for child in children)
            raise Beat2Error(root, "root", f"holds several BEAT2 language folders ({names}) and none is "
                             f"{ENGLISH_FOLDER}", "pass the language folder you want itself")
        children = [english]
    if not children:
        raise Beat2Error(root, "root", f"has no {MOTION_DIR}/ folder and no {_LANGUAGE_FOLDER_GLOB} folder",
                         f"pass the {ENGLISH_FOLDER} folder of a BEAT2 download (or its parent)")
    if not (children[0] / MOTION_DIR).is_dir():
        raise Beat2Error(children[0], MOTION_DIR, "folder missing", f"restore {MOTION_DIR}/ from the BEAT2 download")
    return children[0]


def read_split_file(path: Path, fix: str | None = None) -> dict[str, str]:
    """``id -> type`` from a split CSV like BEAT2's ``train_test_split.csv`` (header ``id,type``, type one of
    :data:`SPLITS`); ``{}`` if the file does not exist.  ``fix`` is the advice of every error message.

    Raises:
        SplitFileError: unreadable, a missing column, a short or empty row, an unknown type, a conflicting id.
    """
    if not path.is_file():
        return {}
    fix = fix or f"restore {SPLIT_FILE} from the BEAT2 download (header 'id,type', type one of {', '.join(SPLITS)})"
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise SplitFileError(path, "file", f"cannot be read ({error})", fix) from error
    header = [name.strip() for name in rows[0]] if rows else []
    missing = [column for column in ("id", "type") if column not in header]
    if missing:
        raise SplitFileError(path, "header", f"missing column(s) {', '.join(missing)} (header is {header})", fix)
    id_column, type_column = header.index("id"), header.index("type")
    splits: dict[str, str] = {}
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue  # blank line
        if len(row) <= max(id_column, type_column):
            raise SplitFileError(path, f"line {line}", f"has {len(row)} columns, expected {len(header)}", fix)
        take, split = row[id_column].strip(), row[type_column].strip()
        if not take:
            raise SplitFileError(path, f"line {line}: id", "is empty", fix)
        if split not in SPLITS:
            raise SplitFileError(path, f"line {line}: type", f"{split!r} for {take!r} is not one of "
                                 f"{', '.join(SPLITS)}", fix)
        if splits.setdefault(take, split) != split:
            raise SplitFileError(path, f"line {line}: id", f"{take!r} is listed as both {splits[take]!r} and "
                                 f"{split!r}", fix)
    return splits


def _files_by_stem(folder: Path, suffix: str) -> dict[str, Path]:
    """Files of ``folder`` ending in ``suffix`` (case-insensitive), by stem; dotfiles (e.g. macOS ``._*``) skipped."""
    if not folder.is_dir():
        return {}
    return {path.stem: path for path in folder.iterdir()
            if path.suffix.lower() == suffix and not path.name.startswith(".") and path.is_file()}


def discover(root: str | os.PathLike[str]) -> Beat2Corpus:
    """Pair the motion, audio and TextGrid files of a BEAT2 language folder by stem.

    Args:
        root: the ``beat_<lang>_v2.0.0`` folder, or a folder holding exactly one such folder (or several, one of
            which is ``beat_english_v2.0.0``, which is then used).

    Raises:
        Beat2Error: ``root`` does not exist, holds no ``smplxflame_30/`` folder, or holds several language
            folders none of which is English.
        SplitFileError: ``train_test_split.csv`` exists but is malformed.
    """
    folder = _language_folder(Path(root))
    splits = read_split_file(folder / SPLIT_FILE)
    found = [_files_by_stem(folder / name, suffix) for name, suffix in PARTNERS]
    takes: list[TakeFiles] = []
    problems: list[Beat2Error] = []
    for stem in sorted(set().union(*found)):
        present = [files.get(stem) for files in found]
        some_file = next(path for path in present if path is not None)
        try:
            take_id = TakeId.parse(stem, some_file)
        except TakeIdError as error:
            problems.append(error)
            continue
        missing = [f"{name}/{stem}{'.TextGrid' if name == TEXTGRID_DIR else suffix}"
                   for (name, suffix), path in zip(PARTNERS, present, strict=True) if path is None]
        if missing:
            problems.append(MissingPartnerError(
                some_file, "partner files", f"take {stem} has no {' and no '.join(missing)}",
                "restore the missing file(s) from the BEAT2 download, or remove the take's other files"))
            continue
        motion, audio, textgrid = present
        takes.append(TakeFiles(take_id, motion, audio, textgrid, splits.get(stem)))
    takes.sort(key=lambda files: files.take_id)
    return Beat2Corpus(root=folder, takes=tuple(takes), problems=tuple(problems), splits=splits)


def load_take(files: TakeFiles) -> Take:
    """Load a take's motion, audio and words, checking that no word ends after the audio.

    Raises:
        MotionFileError, AudioFileError, TextGridError: as raised by :func:`load_motion`, :func:`load_audio` and
            :func:`load_words` (and their subclasses).
    """
    audio = load_audio(files.audio)
    return Take(files=files, motion=load_motion(files.motion), audio=audio,
                transcript=load_words(files.textgrid, audio_duration=audio.duration))
