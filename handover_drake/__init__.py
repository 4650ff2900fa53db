"""handover_drake: robot-to-human handover adapted to the receiver's grasp, in Drake."""

__version__ = "0.1.0"

from handover_drake.rl.envs.registration import register_envs; register_envs()  # noqa: E402,E702
