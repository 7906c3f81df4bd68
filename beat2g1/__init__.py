"""beat2g1: rebuild the ECHO-G robot co-speech dataset from BEAT2 and score Unitree G1 co-speech motion.

The core (``beat2g1.robot``, ``beat2g1.motion``, ``beat2g1.rotations``) imports no other package of this
project; ``filters``, ``benchmark`` and ``leaderboard`` build on it, and ``beat2g1.cli`` ties them together.
"""

__version__ = "0.1.0"
