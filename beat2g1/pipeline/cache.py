"""Content-addressed stage cache: one directory per (stage, key), published atomically.

A key is the sha256 of the stage name, its identity (the fingerprint of its code, the versions of the libraries
under it, the hashes of the asset files it reads: :meth:`beat2g1.pipeline.stages.Stage.identity`), its
configuration (canonical JSON) and the keys or content hashes of its inputs.  An entry is filled in a temporary
directory and renamed into place, so a build killed at any moment leaves either a complete entry or none; a rerun
finds the complete ones and redoes only the rest.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def stage_key(stage: str, identity: object, config: object, *inputs: str) -> str:
    """sha256 of the stage name, its identity (code fingerprint, dependency versions, asset hashes), its config
    (JSON, sorted keys) and its input keys/hashes."""
    payload = json.dumps({"stage": stage, "identity": identity, "config": config, "inputs": list(inputs)},
                         sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()


class StageCache:
    """Cache entries under ``root/<stage>/<key[:2]>/<key>/``."""

    def __init__(self, root: str | os.PathLike[str]):
        self.root = Path(root)

    def path(self, stage: str, key: str) -> Path:
        return self.root / stage / key[:2] / key

    def has(self, stage: str, key: str) -> bool:
        return self.path(stage, key).is_dir()

    @contextmanager
    def writing(self, stage: str, key: str) -> Iterator[Path]:
        """Yield a temporary directory to fill; on success it becomes the entry (first writer wins)."""
        final = self.path(stage, key)
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{key[:12]}.", suffix=".tmp"))
        try:
            yield tmp
            try:
                os.rename(tmp, final)
            except OSError:
                if not final.is_dir():  # anything but "another worker published it first"
                    raise
                shutil.rmtree(tmp)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
