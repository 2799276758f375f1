"""Work in a thread beside the caller's (XLA releases Python's GIL while it compiles), its error raised in
the caller: the compiles :mod:`~mjx_ctrl.training.ppo_jit` runs side by side, the step-0 evaluation's
compile in :mod:`~mjx_ctrl.training.ppo`, MuJoCo Warp's kernels beside an evaluation's compile."""

from __future__ import annotations

import threading
from typing import Any, Callable, Iterable, Optional

__all__ = ["Job", "beside", "join_all"]


class Job:
    """``fn()`` in a daemon thread from construction on; :meth:`join` waits for it."""

    def __init__(self, fn: Callable[[], Any], name: Optional[str] = None):
        self._result: Any = None
        self._error: Optional[BaseException] = None
        self._thread = threading.Thread(target=self._run, args=(fn,), name=name, daemon=True)
        self._thread.start()

    def _run(self, fn) -> None:
        try:
            self._result = fn()
        except BaseException as e:  # noqa: BLE001  (raised by join, in the caller's thread)
            self._error = e

    def wait(self) -> None:
        """Until ``fn`` has ended (returned or raised); raises nothing."""
        self._thread.join()

    def join(self) -> Any:
        """``fn``'s result once it has returned; its exception, raised here, if it raised one."""
        self.wait()
        if self._error is not None:
            raise self._error
        return self._result


def join_all(jobs: Iterable[Job]) -> list:
    """Every job's result, in order, once all have ended (an error waits for the others, then the first
    job's in order is raised)."""
    jobs = list(jobs)
    for job in jobs:
        job.wait()
    return [job.join() for job in jobs]


def beside(side: Callable[[], Any], main: Callable[[], Any], name: Optional[str] = None) -> Any:
    """``side()`` in a thread while ``main()`` runs here; ``main``'s result once both have ended, ``main``'s
    error or else ``side``'s raised here."""
    job = Job(side, name=name)
    try:
        out = main()
    finally:
        job.wait()
    job.join()
    return out
