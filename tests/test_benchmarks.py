"""Every benchmark runs: its ``--tiny`` mode (seconds) ends with exit 0 and a summary line.

The photo benchmarks read ``../shared`` and MediaPipe (the [vision] extra): without them
those that need them skip (``photo_retarget.py --tiny`` and ``perception.py --tiny`` need neither).
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BENCHMARKS = sorted(p.name for p in (REPO / "benchmarks").glob("*.py"))
# the labelled photos of ../shared, seen by MediaPipe
NEEDS_PHOTOS = {"real_grasps.py", "real_vs_synthetic.py", "preregistered_grasps.py", "preregistration_evidence.py"}
EXTRA_ARGS = {"policy_rest.py": ["shipped"]}
SHARED = REPO.parent / "shared" / "real_grasps" / "labels.json"


@pytest.mark.parametrize("name", BENCHMARKS)
def test_benchmark_tiny_mode_runs(name, tmp_path):
    if name in NEEDS_PHOTOS and not (SHARED.is_file() and importlib.util.find_spec("mediapipe")):
        pytest.skip("needs ../shared/real_grasps and MediaPipe (the [vision] extra)")
    out = ["--out", str(tmp_path)] if name in NEEDS_PHOTOS | {"photo_retarget.py"} else []
    environment = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg",
                   "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")]))}
    result = subprocess.run([sys.executable, str(REPO / "benchmarks" / name), *EXTRA_ARGS.get(name, []), "--tiny",
                             *out], cwd=tmp_path, env=environment, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"{name} --tiny failed:\n{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
    last = result.stdout.strip().splitlines()[-1]
    assert "summary" in last.lower() or ":" in last, f"{name}: the last line is no summary: {last!r}"


def test_train_speed_counts_the_cpu_of_a_commands_forkserver_workers(tmp_path):
    """``train_speed._session_cpu`` sums every process of the command's session, the
    workers multiprocessing's forkserver starts (SubprocVecEnv's) too."""
    spec = importlib.util.spec_from_file_location("train_speed", REPO / "benchmarks" / "train_speed.py")
    train_speed = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(train_speed)
    burn = ("import multiprocessing as mp, time\n"
            "def burn(ready):\n"
            "    started = time.process_time()\n"
            "    while time.process_time() - started < 0.3: pass\n"
            "    ready.set(); time.sleep(60)\n"
            "if __name__ == '__main__':\n"
            "    ctx = mp.get_context('forkserver'); ready = ctx.Event()\n"
            "    ctx.Process(target=burn, args=(ready,), daemon=True).start()\n"
            "    print('burnt' if ready.wait(60) else 'no worker', flush=True); time.sleep(60)\n")
    (tmp_path / "burn.py").write_text(burn)  # a file: the forkserver's worker imports its __main__
    process = subprocess.Popen([sys.executable, str(tmp_path / "burn.py")], stdout=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        assert process.stdout.readline().strip() == "burnt"
        seen = {}
        assert train_speed._session_cpu(process.pid, seen) >= 0.3
        assert len(seen) >= 3  # the command, the forkserver and its worker
    finally:
        os.killpg(process.pid, 9)
        process.wait()
