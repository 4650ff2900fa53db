"""``python -m handover_drake.evaluate``: the evaluation protocol (``handover_drake.cli.evaluate``)."""

from handover_drake.cli.errors import run_command
from handover_drake.cli.evaluate import main

if __name__ == "__main__":
    run_command(main)
