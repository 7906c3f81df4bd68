"""The toolkit's one exception family: everything the user can fix is a :class:`Beat2g1Error`.

::

    Beat2g1Error
    ├── InputFileError      a file given as input is unreadable or malformed (BEAT2 takes, SMPL-X parameter
    │   └── FieldError      files, body models, the robot asset, clip, dataset and checkpoint files);
    │                       FieldError names the file, the field, the problem and the fix
    ├── ConfigurationError  a configuration or command-line value is unusable (filter TOML and grids, shared
    │                       inputs named by their flag, split, presets, stage configurations)
    ├── SubmissionError     a benchmark submission cannot be read
    ├── ScoringError        a submission cannot be scored as asked
    └── ExportError         an export cannot be done as asked

Each package raises its own subclasses (``beat2g1.beat2.Beat2Error``, ``beat2g1.smplx.ParamsFileError``,
``filters.ConfigError``, ``benchmark.submission.SubmissionFormatError``, ...).  The families also derive from
``ValueError`` (a bad value or file), so code that caught ``ValueError`` keeps working; nothing of ours catches
``ValueError`` to mean "the user's problem" any more.  The command line prints a :class:`Beat2g1Error`'s message
and exits 2; a long run quarantines an item that raised one (:mod:`beat2g1.quarantine`), and anything else --
a bug of ours -- stops it with its traceback.

:class:`NonFiniteError` is not a member: it is the numerical failure of a computation that met or produced NaN/inf
(e.g. inverse kinematics diverging on one clip), one of the :data:`beat2g1.quarantine.NUMERIC_FAILURES`.
"""

from __future__ import annotations

import os


class Beat2g1Error(Exception):
    """Base of every error the user can fix; the message says what is wrong and how to fix it."""


class InputFileError(Beat2g1Error, ValueError):
    """A file given as input cannot be used; the message names the file."""


class FieldError(InputFileError):
    """A problem with one field of one file; message = f"{path}: {field}: {problem}. Fix: {fix}".

    Attributes:
        path: the offending file or folder (``Path`` or ``str``; a bare stem when there is no file).
        field: which part of the file is wrong, e.g. ``"poses"``, ``"tier 'words'"``, ``"file name"``.
        problem: what is wrong, in words, with the values found.
        fix: what the user should do about it.
    """

    def __init__(self, path: str | os.PathLike[str], field: str, problem: str, fix: str):
        self.path = path
        self.field = field
        self.problem = problem
        self.fix = fix
        super().__init__(f"{path}: {field}: {problem}. Fix: {fix}")

    def __reduce__(self):
        # Exceptions pickle as cls(*self.args) by default, which does not match this signature; keep them
        # picklable so errors survive multiprocessing / ray workers.
        return type(self), (self.path, self.field, self.problem, self.fix)


class ConfigurationError(Beat2g1Error, ValueError):
    """A configuration file or value (a flag, a TOML key, a stage configuration field) is unusable."""


class SubmissionError(Beat2g1Error, ValueError):
    """A benchmark submission cannot be read or used."""


class ScoringError(Beat2g1Error, ValueError):
    """A submission cannot be scored as asked (it does not validate, nothing is scorable, a missing encoder)."""


class ExportError(Beat2g1Error, ValueError):
    """An export cannot be done as asked (bad argument, missing clip or sample, non-empty output); the message
    names the argument and the fix."""


class NonFiniteError(ValueError):
    """NaN/inf where finite numbers are needed: the numerical failure of one computation, not a user error."""
