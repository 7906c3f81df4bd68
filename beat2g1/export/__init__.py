"""Export to the formats G1 trackers read (mjlab motion npz, LAFAN1-style CSV, GMR pickle), with the speech beside
each clip.  The writers are source-agnostic (qpos, fps, words, audio per clip); :mod:`beat2g1.export.dataset_source`
adapts a dataset, ``benchmark.export_source`` a submission."""

from beat2g1.export.dataset_source import dataset_clips, dataset_source_record, select_clip_ids, speech_clip
from beat2g1.export.export import (
    EXPORT_MANIFEST,
    ExportClip,
    ExportConfig,
    ExportError,
    ExportMotion,
    ExportReport,
    check_output,
    export_clips,
)
from beat2g1.export.formats import FORMATS, ExportFormat, output_fps
from beat2g1.export.gmr import GMR_KEYS, gmr_motion
from beat2g1.export.lafan_csv import read_csv
from beat2g1.export.replay import ReplayResult, replay_mjlab
from beat2g1.export.resample import resample_qpos
from beat2g1.export.tracking import MJLAB_KEYS, mjlab_motion

__all__ = [
    "EXPORT_MANIFEST", "FORMATS", "GMR_KEYS", "MJLAB_KEYS", "ExportClip", "ExportConfig", "ExportError",
    "ExportFormat", "ExportMotion", "ExportReport", "ReplayResult", "check_output", "dataset_clips",
    "dataset_source_record", "export_clips", "gmr_motion", "mjlab_motion", "output_fps", "read_csv", "replay_mjlab",
    "resample_qpos", "select_clip_ids", "speech_clip",
]
