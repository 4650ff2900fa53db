"""``python -m handover_drake.sweep``: a grid of training runs on Ray (``handover_drake.cli.sweep``)."""

from handover_drake.cli.errors import run_command
from handover_drake.cli.sweep import main

if __name__ == "__main__":
    run_command(main)
