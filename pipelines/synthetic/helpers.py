"""The synthetic bench's measurements on more than one core: :func:`run_tasks` runs independent
tasks (a module-level function and its arguments, each writing one measurement's files) in the
caller and in helper processes (``python -m pipelines.synthetic.helpers``, the plumbing of
:mod:`pipelines.core.helper_processes`), and returns their results in the tasks' order, so the
campaign written is the same whichever process wrote a measurement (each measurement draws from
its own random stream).

The caller starts at once from the end of the list; each helper takes tasks from the front once
it has started (its start, about a second of imports, would otherwise be waited for). A helper
is a plain module started with ``subprocess``, so nothing of the caller's ``__main__`` runs again
in it (as multiprocessing's spawn would). Tasks write files, so none is run twice: a task's
error in a helper is raised in the caller (the same exception when it can be pickled), and a
helper that dies fails the call; when no helper can be started the caller runs every task.
"""

from __future__ import annotations

import pickle
import subprocess
import threading
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from pipelines.core.helper_processes import feed_helper, receive, send, serve

Task = tuple[Callable[..., Any], tuple[Any, ...]]
"""A module-level function (pickled by name) and its arguments."""

MIN_TASKS_PER_HELPER = 4
"""A helper is started for at least this many tasks (fewer would not pay for its start)."""


_WHO = "synthetic bench helper"


def _answer(task: Task) -> object:
    """A task's result, or its error (the same exception when it can be pickled)."""
    fn, args = task
    try:
        return ("ok", fn(*args))
    except Exception as exc:  # raised in the caller
        try:
            pickle.loads(pickle.dumps(exc))
            return ("error", exc)
        except Exception:
            return ("error", RuntimeError(f"{type(exc).__name__}: {exc}"))


def helper_main() -> None:
    """A helper process: reads tasks from stdin until ``None``, answers each with its result or
    the error text."""
    serve(_answer, _WHO)


def _helper(
    tasks: Sequence[Task],
    work: deque[int],
    lock: threading.Lock,
    results: dict[int, Any],
    errors: dict[int, BaseException],
) -> None:
    """Feed one helper process from the front of ``work`` until it is empty (or a task failed:
    its error in ``errors``, and the work left is cleared)."""

    def run(i: int, proc: subprocess.Popen[bytes]) -> bool:
        try:
            send(proc.stdin, tasks[i])
            status, answer = receive(proc.stdout, _WHO)
        except (OSError, EOFError, pickle.PickleError) as exc:
            status, answer = "error", RuntimeError(f"synthetic bench helper died: {exc}")
        if status != "ok":
            with lock:
                errors[i] = answer
                work.clear()  # the caller stops after its task in hand
            return False
        results[i] = answer
        return True

    feed_helper("pipelines.synthetic.helpers", work, lock, run)


def run_tasks(
    tasks: Sequence[Task],
    workers: int = 1,
    on_result: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """Every task's result, in order; ``workers`` > 1 runs them on that many processes at once
    (the caller's and ``workers - 1`` helpers). ``on_result(i, result)`` is called in the caller
    for each task: as the caller finishes it, a helper's once every task is done."""
    tell = on_result or (lambda _i, _r: None)
    helpers = min(max(workers, 1) - 1, len(tasks) // MIN_TASKS_PER_HELPER)
    if helpers < 1:
        out = []
        for i, (fn, args) in enumerate(tasks):
            out.append(fn(*args))
            tell(i, out[-1])
        return out
    work, lock = deque(range(len(tasks))), threading.Lock()
    results: dict[int, Any] = {}
    errors: dict[int, BaseException] = {}
    threads = [
        threading.Thread(target=_helper, args=(tasks, work, lock, results, errors), daemon=True)
        for _ in range(helpers)
    ]
    for t in threads:
        t.start()
    told: set[int] = set()
    try:
        while True:
            with lock:
                if not work:
                    break
                i = work.pop()
            fn, args = tasks[i]
            results[i] = fn(*args)
            tell(i, results[i])
            told.add(i)
    except BaseException:
        with lock:
            work.clear()  # the helpers stop after their task in hand
        raise
    finally:
        for t in threads:
            t.join()
    if errors:
        raise errors[min(errors)]
    for i in sorted(set(results) - told):  # the helpers' results
        tell(i, results[i])
    return [results[i] for i in range(len(tasks))]


if __name__ == "__main__":
    helper_main()
