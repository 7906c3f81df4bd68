"""The paper's metrics (``benchmark.metrics``): body positions, per-clip statistics, the Fréchet distance.

Fixed-base and world positions, Div, MM, beat alignment (EMAGE's BC constants), mean jerk, foot-ground error,
contact sliding and the Fréchet distance.  The FGD encoder is :mod:`benchmark.fgd`; aggregation over clips, the
gaps to the reference statistics and the confidence intervals are :mod:`benchmark.scoring`.
"""

from benchmark.metrics.beat_alignment import (
    TRIM_POLICY,
    BeatAlignmentConfig,
    alignment_score,
    audio_onsets,
    beat_alignment,
    clip_onsets,
)
from benchmark.metrics.frechet import EPSILON, frechet_distance, gaussian
from benchmark.metrics.motion_statistics import (
    contact_sliding,
    contact_sliding_and_intervals,
    diversity,
    foot_ground_error,
    mean_jerk,
    multimodality,
)
from benchmark.metrics.positions import fixed_base_positions, world_poses

__all__ = [
    "EPSILON", "TRIM_POLICY", "BeatAlignmentConfig", "alignment_score", "audio_onsets", "beat_alignment",
    "clip_onsets", "contact_sliding",
    "contact_sliding_and_intervals", "diversity", "fixed_base_positions", "foot_ground_error", "frechet_distance",
    "gaussian", "mean_jerk", "multimodality", "world_poses",
]
