"""``python -m handover_drake.demo``: the handover demo (``handover_drake.cli.demo``)."""

from handover_drake.cli.demo import main
from handover_drake.cli.errors import run_command

if __name__ == "__main__":
    run_command(main)
