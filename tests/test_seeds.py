"""The held-out test range: trial seeds, and no file of the project that names a test seed."""

import ast
import re
from pathlib import Path

import pytest

from handover_drake.trials.seeds import TEST_SEED_START, TEST_SEED_STOP, is_test_seed, seed_range, trial_seed

REPOSITORY = Path(__file__).resolve().parents[1]
SCANNED = ("handover_drake", "tests", "benchmarks", "notebooks", "docs", "README.md")
# A number as written in text: 1234567, 1_234_567 or 1,234,567.
NUMBER = re.compile(r"(?<![\w.,])\d{1,3}(?:[_,]?\d{3})+(?![\w.])|(?<![\w.])\d+(?![\w.])")


def _files():
    for entry in SCANNED:
        path = REPOSITORY / entry
        yield from ([path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file()))


def _numbers(path: Path):
    if path.suffix == ".py":
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, int) and not isinstance(node.value, bool):
                yield node.value
    elif path.suffix in (".md", ".yml", ".yaml", ".ipynb", ".txt", ".json", ".toml"):
        for match in NUMBER.finditer(path.read_text(errors="replace")):
            yield int(match.group().replace("_", "").replace(",", ""))


def test_no_file_names_a_test_range_seed():
    found = [f"{path.relative_to(REPOSITORY)}: {n}" for path in _files() for n in _numbers(path) if is_test_seed(n)]
    assert not found, "test-range seeds named (the test range is for reports only):\n" + "\n".join(found)


def test_seed_ranges_and_trial_seeds():
    assert trial_seed(0, "wh", 7) == 1007 and trial_seed(TEST_SEED_START, "wc", 0) == TEST_SEED_START
    assert seed_range(0, 100) == "validation" and seed_range(TEST_SEED_START, 100) == "test"
    assert seed_range(TEST_SEED_STOP, 100) == "validation"
    with pytest.raises(ValueError, match="straddles"):
        seed_range(TEST_SEED_START - 2000, 100)
    with pytest.raises(ValueError, match="trial index"):
        trial_seed(0, "wc", 1000)
