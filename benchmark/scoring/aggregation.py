"""How per-clip values become one dataset-level value with its 95% interval.

* :class:`WeightedMean`: ``sum_clips (value x weight) / sum_clips weight`` over the clips where the value is
  finite (weight 1 per clip when none is named); interval: cluster bootstrap over takes of the two sums.
  With a ``reference`` column, the reference's mean on the same clips and weights is recorded beside it
  (the result's ``statistics``), as for a gap.
* :class:`Gap`: ``|P - R|``, the absolute gap between the prediction's and the reference's weighted means
  over the clips where both are finite (the same weights for both); interval: the paired cluster bootstrap.
  The two means are the result's ``statistics``.
* :class:`DatasetLevel`: a function of the whole run (FGD pools every window of every clip; efficiency is
  read from a timing record), with the interval method it states.

Every aggregation returns a :class:`Measured`; the metric's declaration (label, unit, ...) turns it into the
result file's metric object.  The per-clip aggregations' numbers (value, interval, ``n``) follow from the per-clip
columns and the :class:`ClusterBootstrap` alone (:meth:`WeightedMean.estimate`, :meth:`Gap.estimate`), so a result
file's aggregates can be recomputed from its per-clip file (:mod:`benchmark.scoring.recheck`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from benchmark.scoring.intervals import cluster_bootstrap

if TYPE_CHECKING:
    from beat2g1.robot import G1
    from benchmark.scoring.clip_scores import ClipInput
    from benchmark.scoring.score import ReferenceData, ScoreConfig
    from benchmark.submission import Submission

#: What an interval computed by :func:`benchmark.scoring.cluster_bootstrap` is called in the declarations.
CLUSTER_BOOTSTRAP = "cluster bootstrap over takes"
_BOOTSTRAP_METHOD = re.compile(re.escape(CLUSTER_BOOTSTRAP) + r" \((?P<takes>\d+) takes\), (?P<resamples>\d+) "
                               r"resamples, seed (?P<seed>\d+), percentile (?P<percent>\d+)%")


@dataclass(frozen=True)
class ClusterBootstrap:
    """The cluster bootstrap of a run: ``takes`` ``(N,)`` take id per clip (the clusters), ``resamples`` draws with
    seed ``seed``, percentile interval at ``level`` (0-1).  :attr:`method` is the text a result file records as the
    interval method; :meth:`from_method` reads it back."""

    takes: np.ndarray
    resamples: int
    seed: int
    level: float

    @property
    def method(self) -> str:
        """``cluster bootstrap over takes (T takes), R resamples, seed S, percentile P%``."""
        return (f"{CLUSTER_BOOTSTRAP} ({len(np.unique(self.takes))} takes), {self.resamples} resamples, "
                f"seed {self.seed}, percentile {int(round(self.level * 100))}%")

    @classmethod
    def from_method(cls, method: str, takes: np.ndarray) -> ClusterBootstrap:
        """The bootstrap a recorded ``method`` text (:attr:`method`) names, over ``takes``.

        Raises:
            ValueError: ``method`` is not such a text (the message quotes it).
        """
        match = _BOOTSTRAP_METHOD.fullmatch(method)
        if match is None:
            raise ValueError(f"interval method {method!r} is not of the form {CLUSTER_BOOTSTRAP!r} (T takes), "
                             "R resamples, seed S, percentile P%")
        return cls(np.asarray(takes), int(match["resamples"]), int(match["seed"]), int(match["percent"]) / 100.0)

    def interval(self, sums: Mapping[str, np.ndarray],
                 statistic: Callable[[Mapping[str, np.ndarray]], np.ndarray]) -> tuple[float, float] | None:
        """Cluster-bootstrap interval of ``statistic`` over per-clip additive ``sums`` (see ``intervals``)."""
        return cluster_bootstrap(self.takes, sums, statistic, self.resamples, self.seed, self.level)


@dataclass(frozen=True)
class Measured:
    """A metric's outcome before it is labelled: value (None = not computed), 95% interval, how it was
    computed, ``n`` units it is computed from, the constants that change the number, and a note."""

    value: float | None
    interval: tuple[float, float] | None = None
    interval_method: str | None = None
    n: int | None = None
    parameters: Mapping[str, Any] = field(default_factory=dict)
    source: str = "measured"
    note: str | None = None


@dataclass(frozen=True)
class FGDLatents:
    """The FGD encoder's latents of every window of the scored clips, taken clip by clip as they were scored.

    Attributes:
        prediction, reference: ``(N, latent_dim)`` float64, the windows of clip 0 first.
        windows: ``(clips,)`` windows of each clip (the same for both: each clip's two motions are cut to one length).
    """

    prediction: np.ndarray
    reference: np.ndarray
    windows: np.ndarray


@dataclass(frozen=True)
class ScoringRun:
    """Everything a dataset-level aggregation may read about one scored submission.

    Attributes:
        config: the scoring protocol; ``reference`` the split's reference data.
        clips: the scored clips in order (released: their ids, lengths and frame rates only).
        takes: ``(N,)`` take id per clip (the bootstrap's clusters).
        columns: per-clip columns ``name -> (N,)`` float64: ``frames`` and every per-clip metric's columns.
        encoder: the FGD encoder; ``robot`` the robot model; ``submission`` the opened submission.
        latents: the FGD encoder's latents of the clips' windows.
        efficiency: a ``beat2g1 timed-run --json`` record of the method's run, or None.
    """

    config: ScoreConfig
    reference: ReferenceData
    clips: Sequence[ClipInput]
    takes: np.ndarray
    columns: Mapping[str, np.ndarray]
    encoder: Any
    robot: G1
    submission: Submission
    latents: FGDLatents
    efficiency: Mapping[str, Any] | None = None

    @property
    def samples_per_input(self) -> int:
        """Samples the submission has per input."""
        return self.submission.info.samples_per_input

    @property
    def cluster_bootstrap(self) -> ClusterBootstrap:
        """The cluster bootstrap of this run's per-clip metrics (over its takes, with the config's constants)."""
        c = self.config
        return ClusterBootstrap(self.takes, c.bootstrap_resamples, c.seed, c.level)

    @property
    def bootstrap_method(self) -> str:
        """The interval method text of every cluster-bootstrap interval of this run."""
        return self.cluster_bootstrap.method

    def bootstrap(self, sums: Mapping[str, np.ndarray],
                  statistic: Callable[[Mapping[str, np.ndarray]], np.ndarray]) -> tuple[float, float] | None:
        """Cluster-bootstrap interval of ``statistic`` over per-clip additive ``sums`` (see ``intervals``)."""
        return self.cluster_bootstrap.interval(sums, statistic)

    def note(self, template: str | None) -> str | None:
        """``template`` with ``{mm_samples}`` and ``{samples_per_input}`` filled in."""
        if template is None:
            return None
        return template.format(mm_samples=self.config.mm_samples, samples_per_input=self.samples_per_input)


def _no_parameters(run: ScoringRun) -> dict[str, Any]:
    return {}


def _no_note(run: ScoringRun) -> str | None:
    return None


class Aggregation(Protocol):
    """The aggregation part of a metric declaration."""

    #: How the interval is computed (:data:`CLUSTER_BOOTSTRAP`, ..., or ``"none"``).
    interval: str

    def value_columns(self) -> tuple[str, ...]:
        """Per-clip float columns the metric's ``per_clip`` returns (empty for dataset-level metrics)."""
        ...

    def weight_columns(self) -> tuple[str, ...]:
        """Per-clip integer weight columns the metric's ``per_clip`` returns (``frames`` is always there)."""
        ...

    def score(self, run: ScoringRun) -> Measured:
        """The dataset-level outcome."""
        ...


#: The per-clip column every run has: the common-prefix length of each clip (frames).
FRAMES = "frames"


#: Per-clip columns ``name -> (N,)`` float64, as :attr:`ScoringRun.columns` holds them.
Columns = Mapping[str, np.ndarray]


def _weights(columns: Columns, name: str | None, valid: np.ndarray) -> np.ndarray:
    weight = np.ones(valid.size) if name is None else columns[name]
    return np.where(valid, weight, 0.0)


def _ratio_or_none(num: float, den: float) -> float | None:
    return num / den if den > 0 else None


@dataclass(frozen=True, kw_only=True)
class WeightedMean:
    """``sum (value x weight) / sum weight`` over the clips with a finite value.

    Attributes:
        value: the per-clip value column; ``weight`` its weight column (None: 1 per clip).
        counts: what ``n`` reports: ``"clips"`` (clips with a positive weight) or ``"weight"`` (the summed
            weight, when the weight counts units such as contact intervals).
        empty_note: the note when no clip has a value (``{mm_samples}``, ``{samples_per_input}`` filled in).
        parameters: the recorded constants, from the run.
        reference: the reference's per-clip column of the same quantity (None: none); then the value is
            taken over the clips where both are finite, and ``statistic`` names the two means in the
            result's ``statistics`` block.
    """

    value: str
    weight: str | None = None
    counts: str = "clips"
    empty_note: str | None = None
    parameters: Callable[[ScoringRun], Mapping[str, Any]] = _no_parameters
    reference: str | None = None
    statistic: str | None = None
    interval: ClassVar[str] = CLUSTER_BOOTSTRAP

    def __post_init__(self) -> None:
        if (self.reference is None) != (self.statistic is None):
            raise ValueError(f"WeightedMean({self.value!r}): give reference and statistic together (the "
                             "reference's mean is recorded under the statistic's name) or neither")

    def value_columns(self) -> tuple[str, ...]:
        return (self.value,) if self.reference is None else (self.value, self.reference)

    def weight_columns(self) -> tuple[str, ...]:
        return () if self.weight is None else (self.weight,)

    def _valid(self, columns: Columns) -> np.ndarray:
        valid = np.isfinite(columns[self.value])
        return valid if self.reference is None else valid & np.isfinite(columns[self.reference])

    def statistics(self, columns: Columns) -> tuple[float | None, float | None]:
        """The prediction's and the reference's weighted means on the same clips (None without a weight)."""
        valid = self._valid(columns)
        weight = _weights(columns, self.weight, valid)
        den = float(weight.sum())
        pred = float((np.where(valid, columns[self.value], 0.0) * weight).sum())
        ref = float((np.where(valid, columns[self.reference], 0.0) * weight).sum()) if self.reference else 0.0
        return _ratio_or_none(pred, den), (_ratio_or_none(ref, den) if self.reference else None)

    def estimate(self, columns: Columns, bootstrap: ClusterBootstrap) -> Measured:
        """Value, interval, its method and ``n`` from the per-clip ``columns`` alone (no parameters, no note)."""
        valid = self._valid(columns)
        weight = _weights(columns, self.weight, valid)
        sums = {"num": np.where(valid, columns[self.value], 0.0) * weight, "den": weight}
        value = _ratio_or_none(float(sums["num"].sum()), float(sums["den"].sum()))
        n = int(np.count_nonzero(weight)) if self.counts == "clips" else int(weight.sum())
        if value is None:
            return Measured(None, n=n)
        return Measured(value, bootstrap.interval(sums, lambda s: s["num"] / s["den"]), bootstrap.method, n)

    def score(self, run: ScoringRun) -> Measured:
        measured = replace(self.estimate(run.columns, run.cluster_bootstrap), parameters=self.parameters(run))
        return measured if measured.value is not None else replace(measured, note=run.note(self.empty_note))


@dataclass(frozen=True, kw_only=True)
class Gap:
    """``|P - R|``: the gap between the prediction's and the reference's weighted means of a statistic.

    Attributes:
        prediction, reference: the per-clip columns of the statistic; ``weight`` their shared weight column.
        statistic: the name of the two means in the result's ``statistics`` block.
        empty_note, parameters: as in :class:`WeightedMean`; ``n`` counts clips with a positive weight.
        note: the note written with a computed value (e.g. what the value leaves out), from the run.
    """

    prediction: str
    reference: str
    weight: str
    statistic: str
    empty_note: str | None = "no clip where both prediction and reference are defined"
    parameters: Callable[[ScoringRun], Mapping[str, Any]] = _no_parameters
    note: Callable[[ScoringRun], str | None] = _no_note
    interval: ClassVar[str] = f"paired {CLUSTER_BOOTSTRAP}"

    def value_columns(self) -> tuple[str, ...]:
        return (self.prediction, self.reference)

    def weight_columns(self) -> tuple[str, ...]:
        return (self.weight,)

    def _sums(self, columns: Columns) -> dict[str, np.ndarray]:
        pred, ref = columns[self.prediction], columns[self.reference]
        valid = np.isfinite(pred) & np.isfinite(ref)
        weight = _weights(columns, self.weight, valid)
        return {"pred": np.where(valid, pred, 0.0) * weight, "ref": np.where(valid, ref, 0.0) * weight,
                "den": weight}

    def statistics(self, columns: Columns) -> tuple[float | None, float | None]:
        """The prediction's and the reference's weighted means (None without a weight)."""
        sums = self._sums(columns)
        den = float(sums["den"].sum())
        return _ratio_or_none(float(sums["pred"].sum()), den), _ratio_or_none(float(sums["ref"].sum()), den)

    def estimate(self, columns: Columns, bootstrap: ClusterBootstrap) -> Measured:
        """Value, interval, its method and ``n`` from the per-clip ``columns`` alone (no parameters, no note)."""
        sums = self._sums(columns)
        p, r = self.statistics(columns)
        n = int(np.count_nonzero(sums["den"]))
        if p is None or r is None:
            return Measured(None, n=n)
        interval = bootstrap.interval(sums, lambda s: np.abs(s["pred"] / s["den"] - s["ref"] / s["den"]))
        return Measured(abs(p - r), interval, bootstrap.method, n)

    def score(self, run: ScoringRun) -> Measured:
        measured = replace(self.estimate(run.columns, run.cluster_bootstrap), parameters=self.parameters(run))
        note = self.note(run) if measured.value is not None else run.note(self.empty_note)
        return replace(measured, note=note)


def recorded_statistic(aggregate: Aggregation) -> str | None:
    """The name under which ``aggregate`` records the prediction's and the reference's means in the result's
    ``statistics`` block (every :class:`Gap`; a :class:`WeightedMean` with a reference), else None."""
    return getattr(aggregate, "statistic", None)


@dataclass(frozen=True, kw_only=True)
class DatasetLevel:
    """A metric computed from the whole run at once (no per-clip columns): ``function(run) -> Measured``."""

    function: Callable[[ScoringRun], Measured]
    interval: str = "none"

    def value_columns(self) -> tuple[str, ...]:
        return ()

    def weight_columns(self) -> tuple[str, ...]:
        return ()

    def score(self, run: ScoringRun) -> Measured:
        return self.function(run)
