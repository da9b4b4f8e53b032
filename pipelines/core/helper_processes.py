"""Helper processes that run tasks beside the caller: the synthetic bench's measurements
(:mod:`pipelines.synthetic.helpers`) and the report's figures (:mod:`pipelines.report.figure_cache`).

A helper is a plain module started with ``subprocess`` (``python -m <module>``, a fresh
interpreter), so nothing of the caller's ``__main__`` runs again in it (as multiprocessing's spawn
would). Caller and helper talk over the helper's stdin and stdout, one pickled object a message,
each preceded by its length (8 bytes, big-endian); ``None`` tells the helper to stop.

- :func:`send` / :func:`receive`: one message;
- :func:`serve`: the helper's side, answering every task until ``None``;
- :func:`feed_helper`: the caller's side, one helper fed from the front of a shared queue.
"""

from __future__ import annotations

import os
import pickle
import struct
import subprocess
import sys
import threading
from collections import deque
from collections.abc import Callable
from typing import Any


def send(stream: Any, obj: object) -> None:
    """Write one message: the pickled ``obj`` after its length."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(struct.pack(">Q", len(data)))
    stream.write(data)
    stream.flush()


def receive(stream: Any, who: str) -> Any:
    """Read one message; EOFError ("<who> closed its pipe") when the other side closed it."""
    head = stream.read(8)
    if len(head) < 8:
        raise EOFError(f"{who} closed its pipe")
    (size,) = struct.unpack(">Q", head)
    data = stream.read(size)
    if len(data) < size:
        raise EOFError(f"{who} closed its pipe")
    return pickle.loads(data)


def serve(answer: Callable[[Any], object], who: str) -> None:
    """The helper process's loop: reads tasks from stdin until ``None`` and sends each
    ``answer(task)`` back on stdout (print goes to stderr: a stray print must not corrupt the
    pipe)."""
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr
    while (task := receive(stdin, who)) is not None:
        send(stdout, answer(task))


def feed_helper(
    module: str,
    work: deque[int],
    lock: threading.Lock,
    run: Callable[[int, subprocess.Popen[bytes]], bool],
) -> None:
    """Start one helper (``python -m module``) and feed it from the front of ``work`` until the
    queue is empty or ``run(i, proc)`` returns False; then tell it to stop and wait for it (30 s,
    then killed). No helper can be started: returns at once (the caller does the work)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", module],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
        )
    except OSError:
        return
    try:
        while True:
            with lock:
                if not work:
                    break
                i = work.popleft()
            if not run(i, proc):
                break
    finally:
        try:
            send(proc.stdin, None)
            proc.stdin.close()  # type: ignore[union-attr]
        except (OSError, ValueError):
            pass
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
