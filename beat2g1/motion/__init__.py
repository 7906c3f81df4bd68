"""Robot motion: configuration trajectories, the paper's 39-D frame, canonicalisation, normalisation."""

from beat2g1.motion.canonical import Canonicalization, canonicalize
from beat2g1.motion.frame39 import FEATURE_NAMES, NUM_FEATURES, decode, encode
from beat2g1.motion.normalization import NormStats
from beat2g1.motion.robot_motion import FPS, RobotMotion

__all__ = [
    "FEATURE_NAMES", "FPS", "NUM_FEATURES", "Canonicalization", "NormStats", "RobotMotion",
    "canonicalize", "decode", "encode",
]
