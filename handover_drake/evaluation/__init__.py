"""The evaluation protocol (paper: 100 dynamic trials per topology), its jobs and its results,
where the jobs run (a process pool or Ray), and the training sweep."""
