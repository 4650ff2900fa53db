"""Reinforcement learning: the Gymnasium env ``HandoverDrake-v0`` (``rl.envs``), its typed
configuration, PPO presets and training, behaviour cloning and run folders."""
