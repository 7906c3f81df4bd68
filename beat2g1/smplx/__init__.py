"""SMPL-X body model: skeleton, model-file loading, rest joints, batched joint FK and a test stand-in.

A core module (numpy/scipy only; no ``smplx`` or ``chumpy`` package).  Typical use for a BEAT2 take::

    model = load_body_model("SMPLX_NEUTRAL_2020.npz")          # user-supplied, licensed (smplx.md §4)
    joints = rest_joints(model, motion.betas)                   # (55, 3), once per take
    poses = joint_fk(joints, motion.poses, motion.trans)        # Z-up; body faces -y, left +x

Other SMPL-X parameter files (PHUMA ``.npy``, AMASS and ``smplx``-package ``.npz``) are read into BEAT2's
conventions by :func:`load_params` (:mod:`beat2g1.smplx.params`), which also records what it assumed.

Tests use :func:`write_standin_body_model`, a synthetic model in the same file format (NOT SMPL-X).
"""

from beat2g1.smplx.kinematics import CHUNK_FRAMES, Y_UP_TO_Z_UP, JointPoses, axis_angle_to_matrix, joint_fk
from beat2g1.smplx.model import (
    J_REGRESSOR_MIN_WEIGHT,
    J_REGRESSOR_SUM_TOLERANCE,
    REQUIRED_KEYS,
    BodyModel,
    BodyModelError,
    load_body_model,
    rest_joints,
)
from beat2g1.smplx.params import (
    FORMATS,
    PARAMS_VERSION,
    UP_AXES,
    ConventionError,
    MotionSource,
    NonFiniteParamsError,
    ParamsFileError,
    ParamsRateError,
    find_params_files,
    load_params,
    resample,
    speaker_of,
    z_up_to_y_up,
)
from beat2g1.smplx.skeleton import (
    FINGERS,
    HEAD,
    JAW,
    JOINT_NAMES,
    LEFT_ANKLE,
    LEFT_COLLAR,
    LEFT_ELBOW,
    LEFT_EYE,
    LEFT_FOOT,
    LEFT_HAND_JOINTS,
    LEFT_HIP,
    LEFT_KNEE,
    LEFT_SHOULDER,
    LEFT_WRIST,
    NECK,
    NUM_BODY_JOINTS,
    NUM_JOINTS,
    PARENTS,
    PELVIS,
    RIGHT_ANKLE,
    RIGHT_COLLAR,
    RIGHT_ELBOW,
    RIGHT_EYE,
    RIGHT_FOOT,
    RIGHT_HAND_JOINTS,
    RIGHT_HIP,
    RIGHT_KNEE,
    RIGHT_SHOULDER,
    RIGHT_WRIST,
    SPINE1,
    SPINE2,
    SPINE3,
    finger_joints,
)
from beat2g1.smplx.standin import (
    NOTICE,
    PELVIS_POSITION,
    StandinConfig,
    build_standin_arrays,
    floor_height,
    standin_rest_joints,
    standing_trans,
    write_standin_body_model,
)

__all__ = [
    "CHUNK_FRAMES", "FINGERS", "FORMATS", "HEAD", "JAW", "JOINT_NAMES", "J_REGRESSOR_MIN_WEIGHT",
    "J_REGRESSOR_SUM_TOLERANCE", "LEFT_ANKLE", "LEFT_COLLAR", "LEFT_ELBOW", "LEFT_EYE", "LEFT_FOOT",
    "LEFT_HAND_JOINTS", "LEFT_HIP", "LEFT_KNEE", "LEFT_SHOULDER", "LEFT_WRIST", "NECK", "NOTICE", "NUM_BODY_JOINTS",
    "NUM_JOINTS", "PARAMS_VERSION", "PARENTS", "PELVIS", "PELVIS_POSITION", "REQUIRED_KEYS", "RIGHT_ANKLE",
    "RIGHT_COLLAR", "RIGHT_ELBOW", "RIGHT_EYE", "RIGHT_FOOT", "RIGHT_HAND_JOINTS", "RIGHT_HIP", "RIGHT_KNEE",
    "RIGHT_SHOULDER", "RIGHT_WRIST", "SPINE1", "SPINE2", "SPINE3", "UP_AXES", "Y_UP_TO_Z_UP", "BodyModel",
    "BodyModelError", "ConventionError", "JointPoses", "MotionSource", "NonFiniteParamsError", "ParamsFileError",
    "ParamsRateError", "StandinConfig",
    "axis_angle_to_matrix", "build_standin_arrays", "find_params_files", "finger_joints", "floor_height", "joint_fk",
    "load_body_model", "load_params", "resample", "rest_joints", "speaker_of", "standin_rest_joints",
    "standing_trans", "write_standin_body_model", "z_up_to_y_up",
]
