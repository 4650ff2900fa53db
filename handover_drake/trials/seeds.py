"""The trial seeds: a validation range for choosing anything, a test range for reporting.

Trial ``i`` of topology ``t`` from seed base ``b`` uses seed ``b + 1000 * index(t) + i``
(the same receiver, posture and start for every policy). The test range is
[``TEST_SEED_START``, ``TEST_SEED_STOP``): only ``evaluate`` (its default base) reaches it,
and a test checks that no source file, test, notebook or document names a seed in it.
Every other seed is validation: every fitted constant (``handover_drake.tuning``),
benchmark default and test draws there.
"""

from __future__ import annotations

from handover_drake.hand.topologies import TOPOLOGIES

TRIALS_PER_TOPOLOGY_SPAN = 1000  # seeds between two topologies' first trials
TEST_SEED_START = 10**6
TEST_SEED_STOP = 2 * 10**6
VALIDATION_SEED_BASE = 0


def trial_seed(base: int, topology: str, trial: int) -> int:
    """The seed of trial ``trial`` (0 <= trial < 1000) of ``topology`` from seed base ``base``."""
    if not 0 <= trial < TRIALS_PER_TOPOLOGY_SPAN:
        raise ValueError(f"trial index must be in [0, {TRIALS_PER_TOPOLOGY_SPAN}), got {trial}")
    return base + TRIALS_PER_TOPOLOGY_SPAN * TOPOLOGIES.index(topology) + trial


def is_test_seed(seed: int) -> bool:
    return TEST_SEED_START <= seed < TEST_SEED_STOP


def seed_range(base: int, trials: int) -> str:
    """'validation' or 'test': the range that ``trials`` trials of every topology from ``base``
    lie in; ValueError if they straddle an edge of the test range."""
    first, last = base, base + TRIALS_PER_TOPOLOGY_SPAN * (len(TOPOLOGIES) - 1) + trials - 1
    if is_test_seed(first) and is_test_seed(last):
        return "test"
    if last < TEST_SEED_START or first >= TEST_SEED_STOP:
        return "validation"
    raise ValueError(f"seed base {base} with {trials} trials straddles the test range "
                     f"[{TEST_SEED_START}, {TEST_SEED_STOP})")
