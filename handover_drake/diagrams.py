"""``python -m handover_drake.diagrams``: the station's diagram (``handover_drake.cli.diagrams``)."""

from handover_drake.cli.diagrams import main
from handover_drake.cli.errors import run_command

if __name__ == "__main__":
    run_command(main)
