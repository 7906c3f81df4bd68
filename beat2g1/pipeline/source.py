"""Where a build's clips come from: the :class:`Source` interface, and the :class:`Take` every source yields.

A source is a folder of recordings in some layout.  It

* **discovers** its takes (:meth:`Source.discover`): one :class:`Take` per recording, with an id (the prefix of
  its clip ids), a speaker (the unit of the speaker-held-out split) and the source's own record of its files;
  recordings it cannot use become discovery problems, quarantined at stage ``"discover"``;
* **lists splits** if its layout has a split file (:meth:`Source.listed_splits`, read by ``--split csv``); the
  speaker-held-out split needs only the takes' speakers (:meth:`beat2g1.pipeline.SplitConfig.assign`);
* computes **the first stage**, ``segment``: one take in, its clips (``<clip_id>.npz/.wav/.json`` with
  :func:`beat2g1.clip_files.write_clip`, and ``take.json`` with :func:`beat2g1.pipeline.takes.write_take_index`)
  out, into a cache entry (:meth:`Source.segment`); the entry's key holds the fingerprint of
  :attr:`Source.code`, :meth:`Source.segment_config` and :meth:`Source.segment_inputs`; retargeting and
  statistics are then the same for every source;
* **describes itself** in the dataset's manifest (:meth:`Source.describe`, ``stage_configs.source``).

Two sources ship: BEAT2 trees (:class:`beat2g1.pipeline.beat2_source.Beat2Source`) and folders of SMPL-X parameter
files (:class:`beat2g1.pipeline.motions.MotionsSource`).  A third is one module with one class that has these
members; ``tests/pipeline/toy_source.py`` is one.  A source is sent to worker processes inside the build's job, so
it must be picklable (a frozen dataclass of paths and settings) and its paths absolute (a Ray worker runs in the
folder its node was started from, not the driver's), and its module must not import the later stages
(``beat2g1.retarget``, ``filters``): its ``code`` is fingerprinted with everything it imports, so editing the
retargeter would re-run its segmentation.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from beat2g1.errors import FieldError

if TYPE_CHECKING:
    from beat2g1.segment import SegmentConfig


@dataclass(frozen=True)
class Take:
    """One recording of a source, as the build schedules it.

    Attributes:
        id: the take id: unique in the source, the prefix of its clip ids, the key of ``--split csv`` files.
        speaker: who is recorded (the speaker-held-out split holds out whole speakers).
        files: the source's own record of the recording (e.g. :class:`beat2g1.beat2.TakeFiles`), given back to its
            :meth:`Source.segment_inputs` and :meth:`Source.segment`.
    """

    id: str
    speaker: str
    files: Any


@dataclass(frozen=True)
class Discovery:
    """What a source found: ``takes`` sorted by id, and ``problems``: recordings it could not use, as the
    :class:`~beat2g1.errors.FieldError` naming each (quarantined at stage ``"discover"``, e.g. a take missing its
    audio, two files with one take id)."""

    takes: tuple[Take, ...]
    problems: tuple[FieldError, ...] = ()


@runtime_checkable
class Source(Protocol):
    """A place clips come from (module docstring).

    Attributes:
        kind: the source's name in the manifest and in its first stage's key, e.g. ``"beat2"``.
        code: the modules that compute its first stage (fingerprinted with every first-party module they import).
        covers: what its first stage's key holds besides code and configuration, in words (dry-run lines).
    """

    kind: str
    code: tuple[str, ...]
    covers: str

    def discover(self) -> Discovery:
        """Every take and every unusable recording.  Raises an :class:`~beat2g1.errors.InputFileError` when the
        source itself is unusable (no such folder, nothing in it)."""
        ...

    def listed_splits(self, takes: Sequence[Take]) -> Mapping[str, str]:
        """``take id -> split`` of ``takes`` from the source's own split file (``--split csv``); takes it does not
        list are ``"unlisted"``.  Raises an :class:`~beat2g1.errors.InputFileError` naming the file when there is
        none or it is malformed."""
        ...

    def segment_config(self, segment: SegmentConfig) -> dict:
        """The first stage's configuration (JSON), with ``segment``: part of its key."""
        ...

    def segment_inputs(self, take: Take, body_model_sha256: str) -> tuple[str, ...]:
        """Everything the take's segment entry depends on besides code and configuration (content hashes, the
        take id and whatever the clips are named after)."""
        ...

    def segment(self, take: Take, segment: SegmentConfig, folder: Path, body_model: Callable[[], Any]) -> None:
        """Write the take's clips and ``take.json`` into ``folder``; ``body_model()`` gives the build's SMPL-X body
        model for sources that need it.  Raises a :class:`~beat2g1.errors.Beat2g1Error` for a bad recording (it is
        quarantined)."""
        ...

    def describe(self) -> dict:
        """The manifest's ``stage_configs.source``: at least ``{"kind": kind}`` and every setting of the source."""
        ...


def speaker_order(speakers: Sequence[str]) -> list[str]:
    """``speakers`` sorted naturally (runs of digits compared as numbers): BEAT2's ``2_scott`` before ``10_kieks``,
    ``subject2`` before ``subject10``; the speaker-held-out split holds out the last ones."""
    def key(name: str) -> list:
        return [(0, int(part), "") if part.isdigit() else (1, 0, part) for part in re.split(r"(\d+)", name) if part]
    return sorted(set(speakers), key=key)

