"""``python -m handover_drake.recognize``: grasp recognition on photos (``handover_drake.cli.recognize``)."""

from handover_drake.cli.errors import run_command
from handover_drake.cli.recognize import main

if __name__ == "__main__":
    run_command(main)
