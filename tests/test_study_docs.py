"""docs/study.md and docs/benchmark.md hold exactly what the committed results give."""
import os
import subprocess
import sys

import pytest

from analysis import study_docs
from tests.conftest import ROOT


def test_the_study_pages_are_what_the_committed_results_give():
    res = subprocess.run([sys.executable, os.path.join(ROOT, "analysis", "study_docs.py"),
                          "--check"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]


def test_a_hand_written_number_is_found_and_generated_ones_are_not():
    text = ("We find 0.0341 here.\n<!-- generated:x -->\n| 0.12 |\n<!-- /generated:x -->\n"
            "`tAvg=0.5` and θ = 17° are fine\n```\nrun 2.5\n```\n")
    assert study_docs.hand_numbers(text) == ["We find 0.0341 here."]


def test_fill_replaces_one_block_and_refuses_a_missing_one():
    text = "a\n<!-- generated:t -->\nold\n<!-- /generated:t -->\nb"
    assert study_docs.fill(text, "t", "new") == "a\n<!-- generated:t -->\nnew\n<!-- /generated:t -->\nb"
    with pytest.raises(ValueError, match="no block"):
        study_docs.fill(text, "u", "x")
