"""``python -m handover_drake.diagrams [--out diagrams]``: regenerates the station's diagram.

Writes ``station.dot`` from ``Diagram.GetGraphvizString()`` (the station's subsystems
and exported ports) and ``station.svg`` where Graphviz's ``dot`` is installed.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

from handover_drake.files import write_bytes_atomic, write_text_atomic
from handover_drake.station.builder import MakeHandoverStation
from handover_drake.station.scenario import LoadScenario


def write_station_diagram(out: Path, scenario_name: str = "default", max_depth: int = 1) -> list[Path]:
    """Writes the station's .dot (and .svg with Graphviz) into ``out``; returns the paths."""
    station = MakeHandoverStation(LoadScenario(scenario_name=scenario_name))
    dot = station.GetGraphvizString(max_depth=max_depth)
    written = [write_text_atomic(out / "station.dot", dot)]
    dot_program = shutil.which("dot")
    if dot_program:
        svg = subprocess.run([dot_program, "-Tsvg"], input=dot.encode(), capture_output=True, check=True).stdout
        written.append(write_bytes_atomic(out / "station.svg", svg))
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m handover_drake.diagrams",
                                     description="Regenerate the station's diagram (.dot, and .svg with Graphviz).")
    parser.add_argument("--out", type=Path, default=Path("diagrams"))
    parser.add_argument("--scenario", default="default")
    args = parser.parse_args(argv)
    for path in write_station_diagram(args.out, args.scenario):
        print(f"wrote {path}")
    if not shutil.which("dot"):
        print("graphviz 'dot' not found: wrote the .dot only (apt-get install graphviz for the .svg)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
