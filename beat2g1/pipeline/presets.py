"""Retarget presets side by side on the same clips, judged by the dataset's own filters.

Used by ``perf/retarget.py`` and ``beat2g1 demo``.  Each clip is retargeted by every preset in turn, ``rounds``
times (interleaved, so that a machine's load drifts over both alike); a clip's time is its fastest round, its
report, statistics and decision those of the first.  :data:`FIGURES` declares every figure once: label, unit,
how the clips' values combine (frame-weighted mean, max, min or sum), and which filter statistic or report
field it reads; the subject's own value sits beside the robot's where the report has it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

import filters
from beat2g1.beat2 import Beat2Motion
from beat2g1.retarget import Retargeter
from beat2g1.retarget.report import RetargetReport
from filters.clip import ClipKinematics
from filters.decide import Decision

#: Retarget phases timed by :class:`~beat2g1.retarget.clip.Retargeter` (``RetargetResult.seconds``).
PHASES = ("targets", "ik", "refine", "balance", "checks", "report")


@dataclass(frozen=True)
class ClipOutcome:
    """One clip under one preset: its report, fastest end-to-end time (s) and that round's phases (s), and the
    default filters' statistics and decision on the canonical motion."""

    clip_id: str
    report: RetargetReport
    seconds: float
    phases: dict[str, float]
    statistics: dict
    decision: Decision


@dataclass(frozen=True)
class Figure:
    """A figure over a preset's clips: ``value(report, statistics)`` per clip (None: undefined there, left out),
    combined by ``combine`` ("mean": frame-weighted, "max", "min", "sum"), shown times ``scale`` in ``unit``."""

    label: str
    unit: str
    combine: str
    value: Callable[[RetargetReport, dict], float | None]
    scale: float = 1.0


def _contact(key: str, column: int | None = None) -> Callable[[RetargetReport, dict], float | None]:
    def read(report: RetargetReport, _: dict) -> float | None:
        value = report.contacts.get(key)
        return value if column is None or value is None else value[column]
    return read


def _balance(key: str, column: int | None = None) -> Callable[[RetargetReport, dict], float | None]:
    """A figure of the report's balance plan (:func:`beat2g1.retarget.report.balance_report`; None without one)."""
    def read(report: RetargetReport, _: dict) -> float | None:
        if report.balance is None:
            return None
        value = report.balance[key]
        return value if column is None else value[column]
    return read


def _statistic(column: str) -> Callable[[RetargetReport, dict], float | None]:
    return lambda _, statistics: statistics.get(column)


def _ratio(numerator: str, denominator: str) -> Callable[[RetargetReport, dict], float | None]:
    return lambda report, _: report.contacts[numerator] / max(report.contacts[denominator], 1e-12)


#: (figure, the subject's counterpart or None), in print order.
FIGURES: tuple[tuple[Figure, Figure | None], ...] = (
    (Figure("target error mean, reached frames", "mm", "max", lambda r, _: r.target_error_mean_reached_m, 1e3), None),
    (Figure("target error p95, reached frames", "mm", "max", lambda r, _: r.target_error_p95_reached_m, 1e3), None),
    (Figure("unreached frames", "", "sum", lambda r, _: r.unreached_frames), None),
    (Figure("limb direction error", "deg", "mean", lambda r, _: r.limb_direction_error_deg), None),
    (Figure("joint jerk", "rad/s^3", "mean", _contact("joint_jerk_rad_s3")),
     Figure("", "", "mean", _contact("subject_joint_jerk_rad_s3"))),
    (Figure("body jerk p99", "m/s^3", "max", _contact("body_jerk_p99_m_s3")),
     Figure("", "", "max", _contact("subject_body_jerk_p99_m_s3"))),
    (Figure("body jerk p99 / subject's", "", "max", _ratio("body_jerk_p99_m_s3", "subject_body_jerk_p99_m_s3")), None),
    (Figure("knee HF share - subject's, left", "", "max", _contact("knee_high_frequency_excess", 0)), None),
    (Figure("knee HF share - subject's, right", "", "max", _contact("knee_high_frequency_excess", 1)), None),
    (Figure("C-Slide", "m/s", "mean", _contact("c_slide_m_s")),
     Figure("", "", "mean", _contact("subject_c_slide_m_s"))),
    (Figure("C-Slide without contact boundaries", "m/s", "mean", _contact("c_slide_interior_m_s")), None),
    (Figure("planted sole height p50", "mm", "max", _contact("planted_sole_height_p50_m"), 1e3), None),
    (Figure("planted sole height p90", "mm", "max", _contact("planted_sole_height_p90_m"), 1e3),
     Figure("", "", "max", _contact("subject_planted_sole_height_p90_m"), 1e3)),
    (Figure("planted sole speed p90", "cm/s", "max", _contact("planted_sole_speed_p90_m_s"), 1e2), None),
    (Figure("lowest sole point", "mm", "min", _contact("min_sole_height_m"), 1e3), None),
    (Figure("knee on its stop, left", "%", "max", _contact("knee_at_stop_share", 0), 1e2), None),
    (Figure("knee on its stop, right", "%", "max", _contact("knee_at_stop_share", 1), 1e2), None),
    (Figure("penetrating frames (filter's hulls)", "", "sum", lambda r, _: r.penetration_frames), None),
    (Figure("lowest hand-body clearance", "mm", "min", lambda r, _: r.min_clearance_m, 1e3), None),
    (Figure("low feet slide (foot_contact)", "m/s", "max", _statistic("foot_contact.slide_mean_m_s")), None),
    (Figure("self-collision depth", "mm", "max", _statistic("self_collision.max_depth_m"), 1e3), None),
    (Figure("torque peak / motor limit", "", "max", _statistic("torque.torque_peak_ratio")), None),
    (Figure("CoM outside support", "%", "max", _statistic("balance.com_outside_share"), 1e2),
     Figure("", "", "max", _contact("subject_com_outside_share"), 1e2)),
    (Figure("CoM worst outside", "cm", "max", _statistic("balance.com_worst_outside_m"), 1e2), None),
    (Figure("ZMP outside support", "%", "max", _statistic("balance.zmp_outside_share"), 1e2),
     Figure("", "", "max", _contact("subject_zmp_outside_share"), 1e2)),
    (Figure("ZMP worst outside", "cm", "max", _statistic("balance.zmp_worst_outside_m"), 1e2), None),
    (Figure("balance: frames left unbalanced", "", "sum", _balance("left_frames")), None),
    (Figure("balance: pelvis deviation p95", "cm", "max", _balance("pelvis_deviation_m", 1), 1e2), None),
    (Figure("balance: pelvis deviation max", "cm", "max", _balance("pelvis_deviation_m", 2), 1e2), None),
    (Figure("balance: torso lean change p95", "deg", "max", _balance("torso_lean_change_deg", 1)), None),
    (Figure("balance: upper-body target error", "mm", "mean", _balance("upper_body_error_m"), 1e3), None),
)


def combine(figure: Figure, outcomes: Sequence[ClipOutcome]) -> float | None:
    """``figure`` over ``outcomes`` (clips where it is undefined left out; None when it is nowhere defined)."""
    pairs = [(figure.value(o.report, o.statistics), o.report.frames) for o in outcomes]
    pairs = [(float(v), n) for v, n in pairs if v is not None]
    if not pairs:
        return None
    values = np.array([v for v, _ in pairs])
    reduce = {"max": np.max, "min": np.min, "sum": np.sum,
              "mean": lambda v: np.average(v, weights=[n for _, n in pairs])}[figure.combine]
    return figure.scale * float(reduce(values))


@dataclass(frozen=True)
class PresetRun:
    """A preset's outcomes on a set of clips."""

    preset: str
    clips: tuple[ClipOutcome, ...]

    @property
    def frames(self) -> int:
        return sum(o.report.frames for o in self.clips)

    @property
    def frames_per_second(self) -> float:
        return self.frames / sum(o.seconds for o in self.clips)

    @property
    def kept(self) -> int:
        return sum(o.decision.keep for o in self.clips)

    def drops(self) -> dict[str, int]:
        """Clips dropped per filter (a clip failing two filters counts in both)."""
        counts: dict[str, int] = {}
        for outcome in self.clips:
            for name in {f.filter for f in outcome.decision.failures}:
                counts[name] = counts.get(name, 0) + 1
        return dict(sorted(counts.items()))

    def phase_us_per_frame(self) -> dict[str, float]:
        return {p: 1e6 * sum(o.phases.get(p, 0.0) for o in self.clips) / self.frames for p in PHASES}


def compare_presets(retargeters: dict[str, Retargeter], clips: Sequence[tuple[str, Beat2Motion, float]],
                    rounds: int = 1, filter_config: filters.FilterConfig | None = None) -> dict[str, PresetRun]:
    """Retarget ``clips`` (clip id, motion, audio length in s) with each of ``retargeters`` (name -> retargeter),
    interleaved over ``rounds`` (module docstring), and judge each result by ``filter_config`` (default: the
    dataset's default filters)."""
    config = filter_config or filters.default_config()
    first: dict[tuple[str, int], ClipOutcome] = {}
    best: dict[tuple[str, int], tuple[float, dict[str, float]]] = {}
    for _ in range(rounds):
        for index, (clip_id, motion, audio_seconds) in enumerate(clips):
            for name, retargeter in retargeters.items():
                start = time.perf_counter()
                result = retargeter(motion)
                seconds = time.perf_counter() - start
                if (name, index) not in best or seconds < best[name, index][0]:
                    best[name, index] = (seconds, dict(result.seconds))
                if (name, index) not in first:
                    kinematics = ClipKinematics.from_motion(result.motion, audio_seconds, retargeter.robot)
                    statistics = filters.clip_statistics(kinematics, config)
                    first[name, index] = ClipOutcome(clip_id, result.report, 0.0, {}, statistics,
                                                     filters.decide(statistics, config))
    return {name: PresetRun(name, tuple(
        ClipOutcome(o.clip_id, o.report, *best[name, k], o.statistics, o.decision)
        for k in range(len(clips)) for o in [first[name, k]])) for name in retargeters}


def format_comparison(title: str, runs: dict[str, PresetRun]) -> str:
    """A plain-text table of :data:`FIGURES` per preset (and the subject), with kept share, drops and speed."""
    names = list(runs)
    any_run = runs[names[0]]
    width = 40
    lines = [f"{title}: {len(any_run.clips)} clips, {any_run.frames} frames",
             f"{'figure':{width}s}" + "".join(f"{n:>12s}" for n in names) + f"{'subject':>12s}"]

    def cell(value: float | None) -> str:
        return f"{'-':>12s}" if value is None else f"{value:12.3f}"

    lines.append(f"{'kept by the default filters':{width}s}" + "".join(
        f"{f'{r.kept}/{len(r.clips)}':>12s}" for r in runs.values()))
    lines.append(f"{'frames/s (1 core)':{width}s}" + "".join(cell(r.frames_per_second) for r in runs.values()))
    for figure, subject in FIGURES:
        label = f"{figure.label} ({figure.unit})" if figure.unit else figure.label
        row = f"{label:{width}s}" + "".join(cell(combine(figure, r.clips)) for r in runs.values())
        lines.append(row + (cell(combine(subject, any_run.clips)) if subject else ""))
    for name, run in runs.items():
        phases = ", ".join(f"{p} {us:.0f}" for p, us in run.phase_us_per_frame().items())
        lines.append(f"{name}: drops {run.drops() or 'none'}; us/frame {phases}")
    if len(names) > 1:
        base = runs[names[-1]].frames_per_second
        lines.append(", ".join(f"{n} {runs[n].frames_per_second / base:.2f}x" for n in names[:-1])
                     + f" the frames/s of {names[-1]}")
    return "\n".join(lines)
