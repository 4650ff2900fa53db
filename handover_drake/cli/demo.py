"""``python -m handover_drake.demo``: a scripted (no learning) handover for every topology.

For each of the six grasp topologies: the station is built with the receiver's hand
in that topology's waiting posture, differential IK brings the object along a
straight approach into the pose that paper eq. 1 gives for the receiver's keypoints
and the known topology, the
receiver's fingers close, the weld is released and the object must stay in the hand
for 1 s. Prints a per-topology table and writes one self-contained Meshcat HTML
recording per topology, plus ``summary.json``, into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from pydrake.geometry import Meshcat
from rich.console import Console
from rich.table import Table
from tqdm import tqdm

from handover_drake.cli.errors import EXIT_NOTHING_SUCCEEDED, EXIT_OK
from handover_drake.files import write_text_atomic
from handover_drake.grasp.target_refinement import approach_direction
from handover_drake.hand.schunk_postures import template_postures
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.station.builder import MakeHandoverStation
from handover_drake.station.receiver_target import receiver_target
from handover_drake.station.scenario import LoadScenario
from handover_drake.trials.outcome import Status
from handover_drake.trials.scripted_handover import TrialTiming, run_scripted_handover


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m handover_drake.demo", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output folder (default: out/demo)")
    parser.add_argument("--scenario", default="hydroelastic",
                        help="named scenario of station.scenarios.yaml (default: hydroelastic; the closing\n"
                             "hand holds its objects more reliably with hydroelastic contact)")
    parser.add_argument("--topologies", nargs="+", default=list(TOPOLOGIES), choices=TOPOLOGIES, metavar="TOPOLOGY",
                        help=f"topology codes, space-separated (default: all of {' '.join(TOPOLOGIES)})")
    parser.add_argument("--test", action="store_true", help="fast mode: short phases, for tests")
    return parser.parse_args(argv)


def record_html(meshcat: Meshcat) -> str:
    meshcat.PublishRecording()
    return meshcat.StaticHtml()


def main(argv=None) -> int:
    args = parse_args(argv)
    base = LoadScenario(scenario_name=args.scenario)
    timing = TrialTiming(approach=2.0, settle=0.2, close=0.5, hold=1.0) if args.test else TrialTiming()
    args.out.mkdir(parents=True, exist_ok=True)
    meshcat = Meshcat()
    outcomes = []
    started = time.perf_counter()
    for code in tqdm(args.topologies, desc="handover per topology", unit="topology"):
        meshcat.Delete()
        meshcat.DeleteRecording()
        station = MakeHandoverStation(base.replace(topology=code), meshcat)
        outcome = run_scripted_handover(station, template_postures(code)[1], timing, meshcat=meshcat,
                                        X_WT=receiver_target(station, station.CreateDefaultContext(), code, "keypoints"),
                                        approach_from_T=approach_direction(station.scenario.object_name))
        html_path = args.out / f"handover_{code}.html"
        write_text_atomic(html_path, record_html(meshcat))
        outcomes.append({**outcome.as_dict(), "recording": html_path.name})
    elapsed = time.perf_counter() - started
    write_text_atomic(args.out / "summary.json", json.dumps(
        {"scenario": args.scenario, "test_mode": args.test, "wall_time_s": elapsed, "trials": outcomes}, indent=2))
    _print_table(outcomes, elapsed, args.out)
    return EXIT_OK if any(o["status"] == Status.SUCCESS for o in outcomes) else EXIT_NOTHING_SUCCEEDED


def _print_table(outcomes: list[dict], elapsed: float, out: Path) -> None:
    table = Table(title="Scripted handover per topology")
    for column in ("grasp", "reached", "err mm", "err rad", "contacts", "held 1 s", "drift mm", "status"):
        table.add_column(column, no_wrap=True)
    for o in outcomes:
        table.add_row(o["topology"], "yes" if o["reached"] else "no", f"{1000 * o['position_error']:.1f}",
                      f"{max(abs(e) for e in o['orientation_error']):.3f}", str(o["max_contacts_before_closing"]),
                      "yes" if o["held"] else "no", f"{1000 * o['hold_drift']:.1f}", o["status"])
    console = Console(width=max(Console().width, 100))  # room for the status when not on a terminal
    console.print(table)
    successes = sum(o["status"] == "SUCCESS" for o in outcomes)
    console.print(f"{successes}/{len(outcomes)} handovers succeeded in {elapsed:.1f} s; recordings in {out}/")


if __name__ == "__main__":
    from handover_drake.cli.errors import run_command

    run_command(main)
