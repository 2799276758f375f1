"""mjx_ctrl.training.background: work in a thread, its result or its error back in the caller."""

import threading
import time

import pytest

from mjx_ctrl.training import background


def test_job_runs_in_another_thread_and_returns_its_result():
    seen = {}

    def work():
        seen["thread"] = threading.current_thread()
        return 42

    job = background.Job(work, name="probe")
    assert job.join() == 42 and job.join() == 42
    assert seen["thread"] is not threading.main_thread() and seen["thread"].name == "probe"


def test_job_error_is_raised_by_join_not_in_the_thread():
    job = background.Job(lambda: 1 / 0)
    job.wait()  # ended, raised nothing here
    with pytest.raises(ZeroDivisionError):
        job.join()


def test_join_all_waits_for_every_job_then_raises_the_first_in_order():
    done = []

    def slow():
        time.sleep(0.3)
        done.append("slow")
        return "s"

    def fails():
        raise ValueError("first")

    jobs = [background.Job(fails), background.Job(slow), background.Job(lambda: 1 / 0)]
    with pytest.raises(ValueError, match="first"):
        background.join_all(jobs)
    assert done == ["slow"]  # the slow job had ended before the error came back
    assert background.join_all([background.Job(lambda: 1), background.Job(slow)]) == [1, "s"]


def test_beside_runs_side_while_main_runs_and_raises_after_both():
    seen = []

    def side():
        seen.append(threading.current_thread() is threading.main_thread())
        time.sleep(0.2)
        seen.append("side done")

    assert background.beside(side, lambda: "main") == "main"
    assert seen == [False, "side done"]  # side had ended before beside returned

    def side_fails():
        time.sleep(0.2)
        raise ValueError("side")

    with pytest.raises(ValueError, match="side"):
        background.beside(side_fails, lambda: None)
    with pytest.raises(ZeroDivisionError):  # main's error comes first
        background.beside(side_fails, lambda: 1 / 0)
