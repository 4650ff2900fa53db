"""The handover station: a Scenario (``station.scenario``) and the one builder,
``MakeHandoverStation(scenario, meshcat=None)`` (``station.builder``), with the robots, the
object holds, the contact queries and the station's own LeafSystems."""

from handover_drake.station.builder import HandoverStation, MakeHandoverStation
from handover_drake.station.scenario import LoadScenario, Scenario

__all__ = ["HandoverStation", "LoadScenario", "MakeHandoverStation", "Scenario"]
