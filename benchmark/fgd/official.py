"""The dataset's official FGD encoder, and the warning when a score uses another one.

Training the encoder is deterministic on one machine but not across x86 CPUs (the kernels that sum in a
different order -- SIMD widths, FMA contraction, MKL's per-CPU GEMM -- change the last bits, and 12 epochs of
AdamW turn those into different weights; see README "FGD encoder").  FGDs are therefore comparable only between
results scored with the same encoder *file*: every result names its sha256, the leaderboard groups by it, and a
dataset release names the file it publishes as official in ``manifest.json``::

    "fgd_encoder": {"sha256": "<64 hex digits>"}

:func:`official_encoder_sha256` reads that entry, :func:`name_official_encoder` writes it (the release's last step:
the entry is part of ``manifest.json``, so it changes the manifest's sha256, the dataset's identity in every result
scored on it afterwards); :func:`encoder_warning` is what ``beat2g1 score`` prints when the encoder it scores with is
not that file.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from beat2g1.atomic import atomic_path
from beat2g1.dataset import MANIFEST_NAME, DatasetError

#: Key of ``manifest.json`` naming the official encoder: ``{"sha256": hex}``.
OFFICIAL_ENCODER_KEY = "fgd_encoder"
_SHA256 = re.compile(r"[0-9a-f]{64}")


def official_encoder_sha256(dataset_dir: str | os.PathLike[str]) -> str | None:
    """The sha256 (hex) of the encoder file ``manifest.json`` names as official, or None when it names none.

    Raises:
        DatasetError: ``manifest.json`` is unreadable, or its ``fgd_encoder`` entry is not ``{"sha256": hex}``
            (the message names the file and the field).
    """
    path = Path(dataset_dir) / MANIFEST_NAME
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise DatasetError(f"{path}: cannot read the dataset manifest ({error}); rebuild the dataset") from error
    entry = data.get(OFFICIAL_ENCODER_KEY) if isinstance(data, dict) else None
    if entry is None:
        return None
    sha256 = entry.get("sha256") if isinstance(entry, dict) else None
    if not isinstance(sha256, str) or not _SHA256.fullmatch(sha256):
        raise DatasetError(f"{path}: field {OFFICIAL_ENCODER_KEY!r} must be {{\"sha256\": <64 lower-case hex "
                           f"digits>}}, got {entry!r}; fix or remove the entry")
    return sha256


def name_official_encoder(dataset_dir: str | os.PathLike[str], encoder_sha256: str) -> Path:
    """Name the encoder file of sha256 ``encoder_sha256`` (hex) as the official one of ``dataset_dir``: writes
    ``{"sha256": ...}`` under :data:`OFFICIAL_ENCODER_KEY` into its ``manifest.json`` (atomically, in the manifest's
    own layout: sorted keys, one-space indent); returns the manifest's path.

    The manifest's sha256 changes with it, so name the encoder before scoring anything on the release.

    Raises:
        DatasetError: ``manifest.json`` is unreadable, or ``encoder_sha256`` is not 64 lower-case hex digits.
    """
    path = Path(dataset_dir) / MANIFEST_NAME
    if not _SHA256.fullmatch(encoder_sha256):
        raise DatasetError(f"{path}: the official encoder's sha256 must be 64 lower-case hex digits, got "
                           f"{encoder_sha256!r}")
    official_encoder_sha256(dataset_dir)  # the manifest reads, and any entry it has is well formed
    data = json.loads(path.read_text())
    data[OFFICIAL_ENCODER_KEY] = {"sha256": encoder_sha256}
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, sort_keys=True, indent=1, allow_nan=False) + "\n")
    return path


def encoder_warning(dataset_dir: str | os.PathLike[str], encoder_path: str | os.PathLike[str],
                    encoder_sha256: str) -> str | None:
    """The warning for scoring with ``encoder_path`` (sha256 ``encoder_sha256``), None when it is the official one.

    Also None when the manifest names no official encoder (then nothing is known to compare with; the result
    still records the encoder's sha256).
    """
    official = official_encoder_sha256(dataset_dir)
    if official is None or official == encoder_sha256:
        return None
    return (f"{encoder_path}: this FGD encoder (sha256 {encoder_sha256[:12]}) is not the official one of "
            f"{Path(dataset_dir) / MANIFEST_NAME} (field {OFFICIAL_ENCODER_KEY!r}: {official[:12]}); its FGD is "
            "comparable only with results scored with this same file (encoders trained on other CPUs differ); "
            "score with the official file via --encoder PATH to compare with published results")


__all__ = ["OFFICIAL_ENCODER_KEY", "encoder_warning", "name_official_encoder", "official_encoder_sha256"]
