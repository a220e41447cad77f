"""Progress bars in a log: lines, not thousands of carriage-return redraws."""

from __future__ import annotations

import subprocess
import sys


def test_without_a_terminal_a_bar_writes_a_few_plain_lines():
    script = ("import robonet.progress as p\n"
              "p.LOG_INTERVAL_S = 0.0\n"
              "bar = p.progress_bar(range(20000), desc='work')\n"
              "for i in bar:\n"
              "    bar.set_postfix(loss=i)  # as training does at every step\n")
    err = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stderr
    lines = [line for line in err.splitlines() if line]
    assert "\r" not in err and 2 <= len(lines) <= 25, lines
    assert lines[-1].startswith("work: 100%") and "20000/20000" in lines[-1]
