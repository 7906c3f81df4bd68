"""Getting BEAT2 from the Hugging Face hub: only the folders a build reads, at a recorded revision, then checked.

BEAT2 is the hub dataset ``H-Liu1997/BEAT2`` (about 60 h of 25 speakers, one folder per language).  A build reads
three folders of a language and its split table (:mod:`beat2g1.beat2.corpus`): ``smplxflame_30/*.npz`` (motion),
``wave16k/*.wav`` (audio), ``textgrid/*.TextGrid`` (text), ``train_test_split.csv``; :func:`allow_patterns` asks
for exactly those (``--parts`` picks among the three).  The revision (a branch, tag or commit) is resolved to its
commit first, so every file comes from one commit, and that commit is recorded in
``OUT/beat2g1_download.json`` beside what was asked and what arrived.  ``huggingface_hub.snapshot_download`` into
``OUT`` keeps partial files and skips complete ones, so running the same command again resumes an interrupted
download.  Afterwards :func:`check_download` counts the files per folder, pairs the stems across the three folders
(a build uses a take only when all three files exist) and compares every file's size with the hub's listing.

The hub is reached through :class:`Hub` (:class:`HuggingFaceHub` here; tests pass a local stand-in): a missing
network and an unknown revision are :class:`DownloadError` messages that say what to do.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Protocol

from beat2g1.errors import Beat2g1Error

HUB_REPO = "H-Liu1997/BEAT2"
#: ``--languages`` names -> the language folders of the hub repository.
LANGUAGES = {"english": "beat_english_v2.0.0", "chinese": "beat_chinese_v2.0.0", "spanish": "beat_spanish_v2.0.0",
             "japanese": "beat_japanese_v2.0.0"}
#: ``--parts`` names -> (folder, file suffix) a build reads.
PARTS = {"motion": ("smplxflame_30", ".npz"), "audio": ("wave16k", ".wav"), "text": ("textgrid", ".TextGrid")}
SPLIT_FILE = "train_test_split.csv"
RECORD_NAME = "beat2g1_download.json"


class DownloadError(Beat2g1Error, ValueError):
    """BEAT2 cannot be fetched as asked (no network, an unknown revision or repository, a bad option)."""


@dataclass(frozen=True, kw_only=True)
class DownloadConfig:
    """What to fetch.

    Attributes:
        repo: the hub dataset.
        languages: keys of :data:`LANGUAGES`.
        parts: keys of :data:`PARTS`.
        revision: branch, tag or commit of the repository.
    """

    repo: str = HUB_REPO
    languages: tuple[str, ...] = ("english",)
    parts: tuple[str, ...] = tuple(PARTS)
    revision: str = "main"

    def __post_init__(self) -> None:
        for flag, names, known in (("--languages", self.languages, LANGUAGES), ("--parts", self.parts, PARTS)):
            unknown = [n for n in names if n not in known]
            if unknown or not names:
                raise DownloadError(f"{flag}: {', '.join(unknown) or 'nothing'} is not one of {', '.join(known)}; "
                                    f"pass a comma-separated list, e.g. {flag} {','.join(known)}")


def allow_patterns(config: DownloadConfig) -> list[str]:
    """The hub paths to fetch (``fnmatch`` patterns): each part's folder and the split table of each language."""
    patterns = []
    for language in config.languages:
        folder = LANGUAGES[language]
        patterns += [f"{folder}/{PARTS[part][0]}/*" for part in config.parts] + [f"{folder}/{SPLIT_FILE}"]
    return patterns


class Hub(Protocol):
    """The two things a download asks of the hub."""

    def resolve(self, repo: str, revision: str) -> str:
        """The commit ``revision`` names (:class:`DownloadError` when unknown or unreachable)."""

    def fetch(self, repo: str, commit: str, patterns: Sequence[str], out: Path) -> dict[str, int]:
        """Download the files of ``commit`` matching ``patterns`` into ``out`` (resuming); their sizes (bytes) in
        the hub's listing, by path."""


class HuggingFaceHub:
    """:class:`Hub` through ``huggingface_hub`` (``HF_ENDPOINT``, ``HF_TOKEN`` and ``HF_HUB_OFFLINE`` apply)."""

    def resolve(self, repo: str, revision: str) -> str:
        from huggingface_hub import HfApi

        with _hub_errors(repo, revision):
            return HfApi().repo_info(repo, repo_type="dataset", revision=revision).sha

    def fetch(self, repo: str, commit: str, patterns: Sequence[str], out: Path) -> dict[str, int]:
        from huggingface_hub import snapshot_download

        with _hub_errors(repo, commit):
            listing = snapshot_download(repo, repo_type="dataset", revision=commit, allow_patterns=list(patterns),
                                        local_dir=out, dry_run=True)
            snapshot_download(repo, repo_type="dataset", revision=commit, allow_patterns=list(patterns),
                              local_dir=out)
        return {f.filename: int(f.file_size) for f in listing if f.file_size is not None}


class _hub_errors:
    """Turns the client's exceptions for a missing network, an unknown revision or repository into
    :class:`DownloadError` messages with the fix; anything else propagates."""

    def __init__(self, repo: str, revision: str):
        self.repo, self.revision = repo, revision

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, error, trace) -> bool:
        if error is None:
            return False
        from huggingface_hub import constants
        from huggingface_hub.errors import (
            LocalEntryNotFoundError,
            OfflineModeIsEnabled,
            RepositoryNotFoundError,
            RevisionNotFoundError,
        )

        endpoint = constants.ENDPOINT
        if isinstance(error, RevisionNotFoundError):
            raise DownloadError(f"--revision: {self.revision!r} is not a branch, tag or commit of the dataset "
                                f"{self.repo} on {endpoint}; pass one it has (e.g. main)") from None
        if isinstance(error, RepositoryNotFoundError):
            raise DownloadError(f"--repo: no dataset {self.repo} on {endpoint} (or it needs a token: HF_TOKEN); "
                                "check the name on the hub") from None
        import httpx2

        if isinstance(error, (OfflineModeIsEnabled, LocalEntryNotFoundError, httpx2.NetworkError,
                              httpx2.TimeoutException, ConnectionError)):
            raise DownloadError(f"cannot reach the Hugging Face hub at {endpoint} ({type(error).__name__}: "
                                f"{str(error).splitlines()[0] if str(error) else 'no answer'}); check the network "
                                "(or unset HF_HUB_OFFLINE) and run the same command again: it resumes") from None
        return False


@dataclass(frozen=True, kw_only=True)
class FolderCheck:
    """One downloaded folder: its files (of the part's suffix), their bytes, and those whose size differs from the
    hub's listing or is zero."""

    folder: str
    files: int
    bytes: int
    wrong_size: tuple[str, ...] = ()


@dataclass(frozen=True, kw_only=True)
class LanguageCheck:
    """One language folder: its part folders, the stems found in all of them (takes a build can use), the stems
    missing from some, and whether the split table arrived."""

    language: str
    root: str
    folders: tuple[FolderCheck, ...]
    paired: int
    unpaired: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    split_table: bool = False

    @property
    def ok(self) -> bool:
        return self.paired > 0 and self.split_table and not any(f.wrong_size for f in self.folders)


def check_download(out: Path, config: DownloadConfig, expected: Mapping[str, int]) -> list[LanguageCheck]:
    """What arrived in ``out`` (module docstring), per language; ``expected`` are the hub's sizes by path."""
    checks = []
    for language in config.languages:
        root = out / LANGUAGES[language]
        folders, stems = [], {}
        for part in config.parts:
            name, suffix = PARTS[part]
            files = sorted((root / name).glob(f"*{suffix}")) if (root / name).is_dir() else []
            stems[name] = {f.stem for f in files}
            wrong = tuple(f.name for f in files if f.stat().st_size == 0 or expected.get(
                f"{root.name}/{name}/{f.name}", f.stat().st_size) != f.stat().st_size)
            folders.append(FolderCheck(folder=name, files=len(files), bytes=sum(f.stat().st_size for f in files),
                                       wrong_size=wrong))
        everywhere = set.intersection(*stems.values()) if stems else set()
        unpaired = {name: tuple(sorted(found - everywhere)) for name, found in stems.items() if found - everywhere}
        checks.append(LanguageCheck(language=language, root=str(root), folders=tuple(folders), paired=len(everywhere),
                                    unpaired=unpaired, split_table=(root / SPLIT_FILE).is_file()))
    return checks


@dataclass(frozen=True, kw_only=True)
class DownloadReport:
    """What :func:`download` did: the commit, the patterns, the hub's file count and bytes, and the checks."""

    out: Path
    config: DownloadConfig
    commit: str
    patterns: tuple[str, ...]
    expected_files: int
    expected_bytes: int
    checks: tuple[LanguageCheck, ...]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    def to_dict(self) -> dict:
        return {"repo": self.config.repo, "revision": self.config.revision, "commit": self.commit,
                "config": asdict(self.config), "patterns": list(self.patterns),
                "expected": {"files": self.expected_files, "bytes": self.expected_bytes},
                "checks": [{**asdict(c), "ok": c.ok} for c in self.checks]}


def download(out: str | os.PathLike[str], config: DownloadConfig = DownloadConfig(), hub: Hub | None = None,
             ) -> DownloadReport:
    """Fetch BEAT2 into ``out``, check it and write :data:`RECORD_NAME` (module docstring).

    Raises:
        DownloadError: no network, an unknown revision or repository (nothing is written then).
    """
    hub = HuggingFaceHub() if hub is None else hub
    out = Path(out)
    commit = hub.resolve(config.repo, config.revision)
    patterns = tuple(allow_patterns(config))
    out.mkdir(parents=True, exist_ok=True)
    expected = hub.fetch(config.repo, commit, patterns, out)
    report = DownloadReport(out=out, config=config, commit=commit, patterns=patterns, expected_files=len(expected),
                            expected_bytes=sum(expected.values()),
                            checks=tuple(check_download(out, config, expected)))
    (out / RECORD_NAME).write_text(json.dumps(report.to_dict(), indent=1) + "\n")
    return report
