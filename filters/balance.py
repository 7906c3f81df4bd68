"""Balance filter: the centre of mass and the ZMP against the support polygon of the feet in contact.

Per frame, from :func:`beat2g1.dynamics.physical_series` (pinocchio rnea on the clip's q, v, a with
Savitzky–Golay differences on the configuration manifold; the toolkit's foot-contact detector):
``c_t`` the signed margin (m, + inside) of the CoM ground projection to the support polygon, ``z_t``
the same for the ZMP, ``pulling_t`` when the motion needs ``f_z <= 0`` from the floor.  Over the
supported frames ``S`` (at least one foot in contact) of a ``T``-frame clip:

* ``com_worst_outside_m = max(0, -min_{t in S} c_t)``; ``com_outside_share = |{t in S: c_t < 0}| / T``;
* ``zmp_worst_outside_m = max(0, -min_{t in S, not pulling} z_t)``;
  ``zmp_outside_share = |{t: z_t < 0}| / T`` (pulling and unsupported frames count as outside);
* ``pulling_frames`` and ``unsupported_frames`` (no foot in contact; their margin is ``-inf``).

A clip with no supported frame reports 0 m worst margins and shares of 1.
"""

from __future__ import annotations

import numpy as np

from beat2g1.dynamics import DynamicsConfig, physical_series
from filters.clip import ClipKinematics
from filters.config import Section
from filters.registry import Filter, Parameter
from filters.rules import Rule

_DEFAULT = DynamicsConfig()


def dynamics_config(section: Section) -> DynamicsConfig:
    """The :class:`DynamicsConfig` of a ``[balance]`` or ``[torque]`` section (keys it lacks: defaults;
    the contact detector is the toolkit's default, the one of ``[foot_contact]``'s defaults and C-Slide)."""
    keys = section.keys()
    return DynamicsConfig(**{k: section[k] for k in ("window_frames", "polynomial_order", "friction_mu") if k in keys})


def statistics(clip: ClipKinematics, section: Section) -> dict[str, float | int | str]:
    """Per-clip balance statistics (module docstring) under the ``[balance]`` parameters."""
    series = physical_series(clip.motion, dynamics_config(section), clip.robot, torques=False, poses=clip.poses)
    frames = series.num_frames
    supported = series.contact.any(axis=1)
    com = series.com_margin_m[supported]
    zmp = series.zmp_margin_m[supported & ~series.pulling]
    return {
        "balance.com_worst_outside_m": float(max(0.0, -com.min(initial=np.inf))) if com.size else 0.0,
        "balance.com_outside_share": float((com < 0.0).sum() / frames),
        "balance.zmp_worst_outside_m": float(max(0.0, -zmp.min(initial=np.inf))) if zmp.size else 0.0,
        "balance.zmp_outside_share": float((~(series.zmp_margin_m >= 0.0)).sum() / frames),
        "balance.pulling_frames": int(series.pulling.sum()),
        "balance.unsupported_frames": int((~supported).sum()),
    }


FILTER = Filter(
    name="balance",
    statistics=statistics,
    parameters=(
        Parameter(key="window_frames", default=_DEFAULT.window_frames, unit="frames", minimum=3,
                  why="Savitzky-Golay window of the velocity/acceleration differences: 7 frames (0.23 s) with "
                      "order 3 passes gestures (< 3 Hz) and cuts at 4.8 Hz the 30 fps noise a second "
                      "difference amplifies ~900x"),
        Parameter(key="polynomial_order", default=_DEFAULT.polynomial_order, unit="", minimum=2,
                  why="cubic fit: exact for constant-jerk motion, so accelerations are unbiased"),
    ),
    rules=(
        Rule(key="com_outside_share", default=0.75, unit="1",
             meaning="the centre of mass is outside the feet for too long (a sustained lean)",
             why="a G1 that steps with its ZMP in its feet (retargeting v4) still has its CoM outside the "
                 "single-support foot, as walking does: 0-51 % of the frames of the real BEAT2 take's 6 clips, 34 % "
                 "of the PHUMA kick, 0-10 % of the sample's clean takes; the sustained_lean take 0.91-1 (a CoM "
                 "inside the stance foot on every frame would need slower steps than the speaker's, 9-11 frames of "
                 "double support between steps with the feet 0.3-0.58 m apart, measured)"),
        Rule(key="zmp_outside_share", default=0.10, unit="1",
             meaning="the ZMP is outside the support polygon too often",
             why="the ZMP is the centre of pressure: a reference whose ZMP leaves the feet can only be tracked by "
                 "leaving it.  Retargeted by v4 (its ZMP planned inside the planted feet): 0-9.2 % of the frames of "
                 "the real BEAT2 take's 6 clips (the rest: stretches the balance plan leaves, a lifted foot still "
                 "bearing the speaker's weight), 8.2 % of the PHUMA kick (5 of its 15 frames with no foot down), "
                 "0-3.9 % of the sample's clean clips; the sustained_lean take 0.85-0.99, the one_leg_stance take "
                 "0.97-1.  v3 gave 0-46 % on the real take"),
    ),
)
