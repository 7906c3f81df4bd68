"""Benchmark submissions: the folder format (``submission.json`` + ``motions/<clip_id>/<k>.npy``) and its validator.

:func:`open_submission` / :func:`load_submission_info` read a submission and :meth:`Submission.load_sample` turns
each sample into a :class:`~beat2g1.motion.RobotMotion` exactly (frames39 decoded from the reference clip's first
pelvis position, qpos as is, smplx retargeted).  :func:`validate` checks a folder against a dataset split and
returns a :class:`ValidationReport` listing every error and warning at once.  The JSON Schema of
``submission.json`` is ``benchmark/schema/submission.schema.json`` (:data:`SCHEMA_PATH`).
"""

from benchmark.submission.format import (
    FORMAT_VERSION,
    MOTIONS_DIR,
    REPRESENTATIONS,
    SCHEMA_PATH,
    SUBMISSION_FILE,
    Issue,
    Runtime,
    SampleError,
    Submission,
    SubmissionFormatError,
    SubmissionInfo,
    check_entry_name,
    check_info_fields,
    info_from_dict,
    load_sample_file,
    load_submission_info,
    motion_from_array,
    open_submission,
    read_npy,
    retarget_record,
    write_samples,
    write_submission,
)
from benchmark.submission.validate import (
    JOINT_LIMIT_TOLERANCE,
    LENGTH_TOLERANCE,
    MIN_SAMPLES_FOR_MM,
    ValidationReport,
    validate,
)

__all__ = [
    "FORMAT_VERSION", "JOINT_LIMIT_TOLERANCE", "LENGTH_TOLERANCE", "MIN_SAMPLES_FOR_MM", "MOTIONS_DIR",
    "REPRESENTATIONS", "SCHEMA_PATH", "SUBMISSION_FILE", "Issue", "Runtime", "SampleError", "Submission",
    "SubmissionFormatError", "SubmissionInfo", "ValidationReport", "check_entry_name", "check_info_fields",
    "info_from_dict", "load_sample_file", "load_submission_info", "motion_from_array", "open_submission", "read_npy",
    "retarget_record", "validate", "write_samples", "write_submission",
]
