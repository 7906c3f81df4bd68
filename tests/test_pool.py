"""beat2g1.pool: results and errors come back, a hanging or dying item is reported and the run goes on, and the
workers of a driver killed with SIGKILL exit within seconds."""

import contextlib
import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import time

import psutil
import pytest

from beat2g1.pool import RemoteTraceback, Unfinished, WorkerPool


def _square_or_misbehave(item):
    if item == "hang":
        while True:  # an infinite loop that never returns to the driver
            pass
    if item == "die":
        os._exit(3)
    if item == "bug":
        raise KeyError("a bug in the task")
    return item * item


def test_results_come_back_and_an_error_is_raised_in_the_driver_with_the_worker_traceback():
    assert sorted(WorkerPool(2).map(_square_or_misbehave, [1, 2, 3, 4, 5])) == [1, 4, 9, 16, 25]
    with pytest.raises(KeyError, match="a bug in the task") as caught:
        list(WorkerPool(2).map(_square_or_misbehave, [1, "bug", 3]))
    assert isinstance(caught.value.__cause__, RemoteTraceback) and "_square_or_misbehave" in str(caught.value.__cause__)
    with pytest.raises(ValueError, match="workers must be >= 1"):
        WorkerPool(0)


def _record_and_return_none(path):
    with open(path, "w") as handle:
        handle.write("done")


@pytest.mark.parametrize("start_method", [None, "spawn"])
def test_a_task_returning_none_counts_as_done_on_forked_and_spawned_workers(tmp_path, start_method):
    paths = [tmp_path / f"{n}.txt" for n in range(5)]
    assert list(WorkerPool(2, start_method=start_method).map(_record_and_return_none, paths)) == [None] * 5
    assert all(path.read_text() == "done" for path in paths)


def test_a_hanging_item_is_stopped_at_the_time_limit_and_a_dying_one_reported_while_the_rest_go_on():
    pool = WorkerPool(2, time_limit_s=1.0)
    results = list(pool.map(_square_or_misbehave, [2, "hang", 3, "die", 4, 5]))
    unfinished = {r.item: r for r in results if isinstance(r, Unfinished)}
    assert sorted(r for r in results if not isinstance(r, Unfinished)) == [4, 9, 16, 25]
    assert unfinished["hang"].error_type == "TimeLimitExceeded" and "time limit of 1 s" in unfinished["hang"].message
    assert unfinished["die"].error_type == "WorkerDied" and "exit code 3" in unfinished["die"].message
    assert not multiprocessing.active_children()  # every worker, the two replaced ones included, was joined


DRIVER = textwrap.dedent("""
    import time
    from beat2g1.pool import WorkerPool

    def sleep(seconds):
        time.sleep(seconds)
        return seconds

    for _ in WorkerPool(2).map(sleep, [600, 600, 600]):
        pass
""")


def _alive(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_workers_exit_within_seconds_of_the_driver_being_killed_with_sigkill():
    driver = subprocess.Popen([sys.executable, "-c", DRIVER], start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        workers = []
        while time.monotonic() < deadline and len(workers) < 2:
            workers = psutil.Process(driver.pid).children()
            time.sleep(0.05)
        assert len(workers) == 2, "the driver did not start its two workers within 60 s"
        os.kill(driver.pid, signal.SIGKILL)  # the driver only: its workers are not signalled
        driver.wait()
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(_alive(w.pid) for w in workers):
            time.sleep(0.05)
        assert not [w.pid for w in workers if _alive(w.pid)], "workers outlived their SIGKILLed driver by 5 s"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(driver.pid, signal.SIGKILL)
