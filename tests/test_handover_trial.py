"""The physical handover check per topology, and the demo in --test mode."""

import json

import cv2
import numpy as np
import pytest
from PIL import Image

from handover_drake.cli import demo
from handover_drake.hand.receivers import get_receiver
from handover_drake.hand.topologies import TOPOLOGIES
from handover_drake.station.builder import MakeHandoverStation
from handover_drake.station.scenario import LoadScenario
from handover_drake.geometry import within_tolerances
from handover_drake.trials.closing import TrialTiming
from handover_drake.trials.scripted_handover import run_scripted_handover

SVH = get_receiver("schunk_svh")

pytestmark = pytest.mark.slow  # simulation-heavy, training or notebooks

@pytest.mark.parametrize("code", TOPOLOGIES)
def test_receiver_hand_holds_the_object_for_one_second_after_release(code):
    station = MakeHandoverStation(LoadScenario(scenario_name="hydroelastic").replace(topology=code))
    outcome = run_scripted_handover(station, SVH.template_postures(code)[1],
                                    TrialTiming(approach=2.0, settle=0.2, close=0.5, hold=1.0))
    assert within_tolerances(outcome.position_error, outcome.orientation_error), outcome
    assert outcome.contacts_before_closing == 0, outcome
    assert outcome.held and outcome.hold_drift < 0.02, outcome
    assert outcome.status == "SUCCESS"


def test_a_simulation_that_fails_in_the_closing_drops_the_object():
    station = MakeHandoverStation(LoadScenario(scenario_name="hydroelastic").replace(topology="wc"))
    nan_posture = np.full(len(SVH.template_postures("wc")[1]), np.nan)  # Drake raises on a NaN desired state
    outcome = run_scripted_handover(station, nan_posture, TrialTiming(approach=0.2, settle=0.1, close=0.2, hold=0.2))
    assert outcome.held is False and np.isnan(outcome.hold_drift), outcome


@pytest.mark.parametrize("mode", [["--scripted"], []], ids=["scripted", "learned"])
def test_demo_test_mode_writes_recordings_pictures_an_animation_and_a_summary(mode, tmp_path, capsys):
    assert demo.main([*mode, "--test", "--topologies", "wc", "--out", str(tmp_path), "--no-progress"]) == 0
    html = (tmp_path / "handover_wc.html").read_text()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:200].lower()
    assert "meshcat" in html.lower() and 10_000 < len(html) <= 3_000_000  # thinned: 12 frames/s, no hidden geometry
    assert "animator.duration - " in html  # it opens a moment before the hand closes
    picture = cv2.imread(str(tmp_path / "handover_wc.png"))
    assert picture.shape == (480, 640, 3) and picture.std() > 10  # a rendered scene, not a blank
    with Image.open(tmp_path / "handover_wc.gif") as animation:
        assert animation.n_frames > 5
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["trials"][0]["topology"] == "wc"
    assert summary["trials"][0]["status"] == "SUCCESS"
    assert summary["fidelity"] == "dynamic" and summary["shield_margin"] == (None if mode else 0.001)
    assert summary["policy"] == ("scripted approach" if mode else "shipped (best_model.zip)")  # --policy's default
    named = {trial[key] for trial in summary["trials"] for key in ("recording", "picture", "animation") if key in trial}
    assert {path.name for path in tmp_path.iterdir()} == named | {"summary.json"}  # exactly the files beside it
    out = capsys.readouterr().out
    assert ("learned" in out) == (not mode) and all(name in out.replace("\n", "") for name in named)
    assert ("learned handover, shipped (best_model.zip)" in out) == (not mode)  # the table's title names the policy
    with pytest.raises(ValueError, match="holds an earlier run"):
        demo.main([*mode, "--test", "--topologies", "wc", "--out", str(tmp_path), "--no-progress"])


def test_demo_rejects_an_unknown_topology(capsys):
    with pytest.raises(SystemExit) as exit_status:
        demo.main(["--test", "--topologies", "xx"])
    assert exit_status.value.code == 2 and "invalid choice: 'xx'" in capsys.readouterr().err


def test_demo_refuses_the_hold_check_flag_without_a_photo(capsys):
    assert demo.main(["--test", "--no-hold-check"]) == 2
    assert "--no-hold-check is for --photo" in capsys.readouterr().err
