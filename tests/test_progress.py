"""Progress: a bar on a terminal; off a terminal a plain line at the start and the end, and between them at most one
per 10 % and 30 s, whichever is rarer (never a redrawn bar)."""

import io

from beat2g1 import progress
from beat2g1.progress import Progress, StageProgress, track


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _clock(monkeypatch, seconds_per_call: float) -> None:
    ticks = iter(range(10**7))
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(ticks) * seconds_per_call)


def test_off_a_terminal_a_fast_loop_is_its_first_and_last_line(monkeypatch):
    _clock(monkeypatch, 0.001)  # 1,500 steps in about 3 s: no 30 s pass, so no line between
    log = io.StringIO()
    with Progress("SGDiT train", 1500, unit="steps", stream=log) as bar:
        for step in range(1500):
            bar.advance(loss=f"{1.0 / (step + 1):.4f}")
            if step == 749:
                bar.write("step 750: loss 0.0013")
    lines = log.getvalue().splitlines()
    assert len(lines) == 3 and "\r" not in log.getvalue()
    assert lines[0].startswith("SGDiT train: 0/1500 steps (0%)") and lines[1] == "step 750: loss 0.0013"
    assert lines[-1].startswith("SGDiT train: 1500/1500 steps (100%); loss 0.0007")


def test_off_a_terminal_a_slow_loop_reports_each_tenth_at_most(monkeypatch):
    _clock(monkeypatch, 4.0)  # 4 s per call of the clock, 0.1 % per step: 30 s pass every 8 steps
    log = io.StringIO()
    list(track(range(1000), "retargeting", stream=log))
    lines = log.getvalue().splitlines()
    shares = [int(line.split("(")[1].split("%")[0]) for line in lines]
    assert shares == [*range(0, 101, 10), 100]  # the start, one per 10 %, the end
    assert all(line.startswith("retargeting: ") for line in lines)


def test_off_a_terminal_a_long_loop_reports_every_30_seconds_at_most(monkeypatch):
    _clock(monkeypatch, 1.0)  # 1 s per call: 10 % of 20 steps every 2 s, so the 30 s bound decides
    log = io.StringIO()
    list(track(range(20), "rendering", stream=log))
    assert len(log.getvalue().splitlines()) == 2 + 20 // 30
    unknown = io.StringIO()
    list(track(iter(range(300)), "reading", stream=unknown))  # no total: a line per 30 s only
    lines = unknown.getvalue().splitlines()
    assert 1 + 300 // 30 <= len(lines) <= 2 + 300 // 30


def test_a_note_shows_above_a_bar_and_never_in_a_log():
    terminal, log = Terminal(), io.StringIO()
    for stream in (terminal, log):
        with Progress("SGDiT train", 10, stream=stream) as bar:
            bar.advance()
            bar.note("step 1: EMA val 0.5")
    assert "step 1: EMA val 0.5" in terminal.getvalue() and "EMA val" not in log.getvalue()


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
