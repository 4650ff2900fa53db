"""The evaluation protocol (paper: 100 dynamic trials per topology), its jobs and its results."""
