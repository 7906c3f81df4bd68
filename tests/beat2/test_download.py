"""``beat2g1 download`` without a network: a local stand-in of the hub's files for what is fetched, checked and
recorded, and the real client against loopback for the errors (no network, an unknown revision)."""

from __future__ import annotations

import json
import shutil
import socket
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from beat2g1.beat2 import discover
from beat2g1.beat2.download import (
    LANGUAGES,
    RECORD_NAME,
    DownloadConfig,
    DownloadError,
    HuggingFaceHub,
    allow_patterns,
    download,
)
from beat2g1.cli import main

COMMIT = "0123456789abcdef0123456789abcdef01234567"


class LocalHub:
    """The hub's files of one commit in a local folder; ``fetch`` filters paths with the client's own matcher and
    copies them (``truncate`` cuts one file short, as an interrupted download leaves it)."""

    def __init__(self, files: Path, truncate: str | None = None):
        self.files, self.truncate, self.fetched = files, truncate, []

    def resolve(self, repo: str, revision: str) -> str:
        if revision not in ("main", COMMIT):
            raise DownloadError(f"--revision: {revision!r} is not a branch, tag or commit of {repo}")
        return COMMIT

    def fetch(self, repo, commit, patterns, out):
        from huggingface_hub.utils import filter_repo_objects

        listing = sorted(p.relative_to(self.files).as_posix() for p in self.files.rglob("*") if p.is_file())
        chosen = list(filter_repo_objects(listing, allow_patterns=list(patterns)))
        for path in chosen:
            target = out / path
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(self.files / path, target)
            if path == self.truncate:
                target.write_bytes(target.read_bytes()[:10])
        self.fetched = chosen
        return {path: (self.files / path).stat().st_size for path in chosen}


@pytest.fixture(scope="module")
def hub_files(sample_corpus, tmp_path_factory):
    """The sample corpus laid out as the hub repository, with the folders a build does not read."""
    _, english = sample_corpus
    files = tmp_path_factory.mktemp("hub")
    shutil.copytree(english, files / LANGUAGES["english"])
    for extra in ("beat_english_v2.0.0/sem/2_scott_0_1_1.txt", "beat_english_v2.0.0/weights/vocab.pkl",
                  "beat_chinese_v2.0.0/wave16k/10_kieks_2_1_1.wav", "README.md"):
        (files / extra).parent.mkdir(parents=True, exist_ok=True)
        (files / extra).write_text("not read by a build")
    (files / "beat_english_v2.0.0" / "wave16k" / "9_lonely_0_1_1.wav").write_bytes(b"RIFF")  # no motion, no text
    return files


def test_only_the_folders_a_build_reads_are_fetched_and_checked(hub_files, tmp_path):
    hub = LocalHub(hub_files)
    report = download(tmp_path / "beat2", DownloadConfig(), hub)
    assert report.commit == COMMIT and report.ok
    assert not any("/sem/" in p or "/weights/" in p or "chinese" in p or p == "README.md" for p in hub.fetched)
    (check,) = report.checks
    root = tmp_path / "beat2" / LANGUAGES["english"]
    takes = discover(root)
    assert check.paired == len(takes.takes) and check.split_table
    counts = {f.folder: f.files for f in check.folders}
    assert counts["wave16k"] == counts["smplxflame_30"] + 1 == counts["textgrid"] + 1
    assert check.unpaired == {"wave16k": ("9_lonely_0_1_1",)}
    record = json.loads((tmp_path / "beat2" / RECORD_NAME).read_text())
    assert record["commit"] == COMMIT and record["revision"] == "main" and record["expected"]["files"] == len(
        hub.fetched)


def test_a_truncated_file_fails_the_check_and_the_command_exits_1(hub_files, tmp_path, monkeypatch, capsys):
    wav = sorted((hub_files / "beat_english_v2.0.0" / "wave16k").glob("*.wav"))[0]
    monkeypatch.setattr("beat2g1.beat2.download.HuggingFaceHub",
                        lambda: LocalHub(hub_files, truncate=wav.relative_to(hub_files).as_posix()))
    assert main(["download", "--out", str(tmp_path / "b")]) == 1
    out = capsys.readouterr().out
    assert f"1 file(s) of the wrong size (interrupted? run the same command again): {wav.name}" in out
    assert "next: beat2g1 build" not in out


def test_the_command_prints_the_build_that_follows(hub_files, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("beat2g1.beat2.download.HuggingFaceHub", lambda: LocalHub(hub_files))
    assert main(["download", "--out", str(tmp_path / "b"), "--revision", COMMIT]) == 0
    out = capsys.readouterr().out
    assert f"commit {COMMIT}" in out
    assert (f"next: beat2g1 build --beat2 {tmp_path / 'b' / 'beat_english_v2.0.0'} --body-model "
            "PATH/TO/SMPLX_NEUTRAL_2020.npz --out english-dataset") in out


def test_bad_options_name_the_flag(tmp_path, capsys):
    assert main(["download", "--out", str(tmp_path), "--languages", "klingon"]) == 2
    assert "--languages: klingon is not one of english, chinese, spanish, japanese" in capsys.readouterr().err
    assert allow_patterns(DownloadConfig(parts=("audio",))) == ["beat_english_v2.0.0/wave16k/*",
                                                                 "beat_english_v2.0.0/train_test_split.csv"]


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_no_network_is_a_clear_error(monkeypatch):
    from huggingface_hub import constants

    monkeypatch.setattr(constants, "ENDPOINT", f"http://127.0.0.1:{_closed_port()}")  # nothing listens there
    with pytest.raises(DownloadError, match="cannot reach the Hugging Face hub at http://127.0.0.1:.*run the same "
                                            "command again: it resumes"):
        HuggingFaceHub().resolve("H-Liu1997/BEAT2", "main")
    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", True)
    with pytest.raises(DownloadError, match="cannot reach the Hugging Face hub"):
        HuggingFaceHub().resolve("H-Liu1997/BEAT2", "main")


class _NoSuchRevision(BaseHTTPRequestHandler):
    """Answers every request as the hub answers an unknown revision."""

    def do_GET(self):  # noqa: N802 (http.server's name)
        self.send_response(404)
        self.send_header("X-Error-Code", "RevisionNotFound")
        self.send_header("X-Error-Message", "Invalid rev id: v9")
        self.send_header("Content-Type", "application/json")
        body = b'{"error": "Invalid rev id: v9"}'
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args):
        pass


def test_an_unknown_revision_is_a_clear_error(monkeypatch):
    from huggingface_hub import constants

    server = ThreadingHTTPServer(("127.0.0.1", 0), _NoSuchRevision)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        monkeypatch.setattr(constants, "ENDPOINT", f"http://127.0.0.1:{server.server_address[1]}")
        with pytest.raises(DownloadError, match="--revision: 'v9' is not a branch, tag or commit of the dataset "
                                                "H-Liu1997/BEAT2"):
            HuggingFaceHub().resolve("H-Liu1997/BEAT2", "v9")
    finally:
        server.shutdown()
        server.server_close()
