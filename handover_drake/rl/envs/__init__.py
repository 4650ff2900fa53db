"""Gymnasium envs of the handover: ``HandoverDrake-v0`` (``handover_env.HandoverEnv``)."""
