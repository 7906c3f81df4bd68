"""Progress: a bar on a terminal; off a terminal a plain line at most every 10 % or 10 s (never a redrawn bar)."""

import io

from beat2g1 import progress
from beat2g1.progress import Progress, StageProgress, track


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_off_a_terminal_progress_is_a_line_per_tenth(monkeypatch):
    log = io.StringIO()
    with Progress("SGDiT train", 1500, unit="steps", stream=log) as bar:
        for step in range(1500):
            bar.advance(loss=f"{1.0 / (step + 1):.4f}")
            if step == 749:
                bar.write("step 750: loss 0.0013")
    lines = log.getvalue().splitlines()
    assert len(lines) <= 14 and "\r" not in log.getvalue()  # a first line, one per 10 %, the end, one message
    assert lines[0].startswith("SGDiT train: 0/1500 steps (0%)") and "step 750: loss 0.0013" in lines
    assert lines[-1].startswith("SGDiT train: 1500/1500 steps (100%); loss 0.0007")


def test_off_a_terminal_a_slow_loop_reports_every_ten_seconds(monkeypatch):
    clock = iter(range(0, 10_000, 4))  # 4 s per call of the clock
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(clock))
    log = io.StringIO()
    list(track(range(1000), "retargeting", stream=log))  # 0.1 % per step: only the time triggers lines
    lines = log.getvalue().splitlines()
    assert 150 <= len(lines) <= 700 < 1000  # about one line per 10 s of the (fake) clock, not one per step
    assert all(line.startswith("retargeting: ") for line in lines)


def test_on_a_terminal_it_is_a_bar_and_disabled_it_is_nothing():
    terminal = Terminal()
    with StageProgress(("segment", "retarget"), {"segment": 2}, stream=terminal) as bar:
        bar.advance("segment")
        bar.advance("retarget", 5, grow=True)
    assert "segment" in terminal.getvalue() and "\x1b[" in terminal.getvalue()  # rich's live display
    quiet = io.StringIO()
    assert list(track([1, 2, 3], "nothing", enabled=False, stream=quiet)) == [1, 2, 3] and quiet.getvalue() == ""
    lines = io.StringIO()
    with StageProgress(("segment", "retarget"), {"segment": 2}, stream=lines) as bar:
        bar.advance("segment")
        bar.advance("retarget", 5, grow=True)
        bar.advance("segment")
    assert lines.getvalue().splitlines()[-1].startswith("segment 2/2, retarget 5/5")
