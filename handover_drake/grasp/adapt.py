"""``python -m handover_drake.grasp.adapt``: the grasp classifier adapted to one person (runs ``handover_drake.cli.adapt``).

Run by name, not imported: this entry sits in the grasp layer, the command in cli (above it).
"""

import runpy

if __name__ == "__main__":
    runpy.run_module("handover_drake.cli.adapt", run_name="__main__", alter_sys=True)
