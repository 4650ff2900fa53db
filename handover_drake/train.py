"""``python -m handover_drake.train``: PPO training (``handover_drake.cli.train``)."""

from handover_drake.cli.errors import run_command
from handover_drake.cli.train import main

if __name__ == "__main__":
    run_command(main)
