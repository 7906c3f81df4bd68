"""One error family: every error the user can fix is a Beat2g1Error of one family per kind; the command line prints
it (exit 2); anything else is a bug and shows its traceback."""

import argparse
import pickle

import pytest

from beat2g1 import errors
from beat2g1.beat2 import Beat2Error, MotionFileError
from beat2g1.clip_files import ClipFileError
from beat2g1.command import Command, build_parser, run_command_line
from beat2g1.dataset import DatasetError
from beat2g1.export import ExportError
from beat2g1.inputs import InputError
from beat2g1.robot import RobotAssetError
from beat2g1.smplx import BodyModelError, ConventionError, ParamsFileError
from benchmark.baselines.sgdit.checkpoint import CheckpointError
from benchmark.fgd.encoder import EncoderFileError
from benchmark.scoring import ScoreError
from benchmark.submission import SampleError, SubmissionFormatError
from filters import ConfigError, StatisticsFileError

FAMILIES = {
    errors.InputFileError: (Beat2Error, MotionFileError, ParamsFileError, ConventionError, BodyModelError,
                            RobotAssetError, ClipFileError, DatasetError, StatisticsFileError, EncoderFileError,
                            CheckpointError),
    errors.ConfigurationError: (ConfigError, InputError),
    errors.SubmissionError: (SubmissionFormatError, SampleError),
    errors.ScoringError: (ScoreError,),
    errors.ExportError: (ExportError,),
}


def test_every_package_error_is_in_one_family():
    for family, members in FAMILIES.items():
        assert issubclass(family, errors.Beat2g1Error)
        for member in members:
            assert issubclass(member, family), member
            assert sum(issubclass(member, other) for other in FAMILIES) == 1, member
    # An SMPL-X parameter file is an input file of the toolkit, not a BEAT2 file; its errors still survive workers.
    assert not issubclass(ParamsFileError, Beat2Error) and issubclass(ParamsFileError, errors.FieldError)
    error = ConventionError("a.npz", "up axis", "cannot be told", "pass up_axis")
    assert type(pickle.loads(pickle.dumps(error))) is ConventionError and str(error) == (
        "a.npz: up axis: cannot be told. Fix: pass up_axis")
    assert not issubclass(errors.NonFiniteError, errors.Beat2g1Error)  # a numeric failure, not a user error


def _program(run):
    def arguments(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--value", default="x")

    return build_parser("prog", "test program", (Command(name="go", help="go", arguments=arguments, run=run),))


def test_the_command_line_prints_the_family_and_lets_a_bug_through(capsys):
    def usage(args):
        raise errors.ConfigurationError(f"--value {args.value!r}: expected a number")

    assert run_command_line(_program(usage), ["go", "--value", "y"]) == 2
    assert capsys.readouterr().err == "prog go: --value 'y': expected a number\n"

    def bug(args):
        return {}["missing"]

    with pytest.raises(KeyError, match="missing"):  # a traceback, not a polite exit
        run_command_line(_program(bug), ["go"])


def test_a_command_error_of_the_toolkit_is_exit_2(tmp_path, capsys):
    from beat2g1.cli import main

    grid = tmp_path / "grid.toml"
    grid.write_text("version = 1\n")
    assert main(["ablate", "--stats", str(tmp_path / "none.parquet"), "--grid", str(grid)]) == 2
    assert "beat2g1 ablate: " in capsys.readouterr().err
    assert main(["export", str(tmp_path), "--format", "mjlab", "--out", str(tmp_path / "out")]) == 2
    assert "is neither a dataset (manifest.json) nor a benchmark submission (submission.json)" in \
        capsys.readouterr().err
