"""Closed-loop control around the station: the twist command and its clearance shield, the
observation and reward (paper eq. 2), the servos, the PPO policy controller and the loop builders."""
