"""Where a plug-in's code runs: worker processes that it can only harm itself in.

A plug-in is someone else's code.  tdetsm imports it, builds it and steps it only here, in
worker processes (``python -P -m tdetsm_cli.control.worker``, worker.py) that the command's own
process survives:

- whatever the plug-in does (raise any exception, ``sys.exit``, ``os._exit``, ``os.abort``, a
  signal, a hang past ``time_limit()``), the run it was in comes back as that run's
  ``PluginError`` with a one-line reason, and a new worker takes the next run;
- what it writes to its fd 1 (``print``, ``os.write(1, ...)``, at import too) goes to the
  command's stderr: the worker's fd 1 is not the channel, nor the command's stdout;
- its threads end with its worker: a worker is killed when the command is done with it, and
  dies with the command (``PR_SET_PDEATHSIG``, and a watchdog on the parent);
- a worker ignores SIGINT: Ctrl-C is the command's to handle (exit 130), and the command
  kills its workers on the way out.

The command's own process never imports a plug-in: it checks a spec's form statically
(``plugins.check_spec``) and asks a worker what the plug-in takes (``inspect``).

Messages are pickled, each preceded by its length (8 bytes, little-endian), on the worker's
stdin (requests) and on a copy of its original fd 1 (replies).
"""

from __future__ import annotations

import atexit
import contextlib
import os
import pickle
import selectors
import signal
import struct
import subprocess
import sys
import threading
import warnings
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from ..errors import UserInputError

TIME_LIMIT = 600.0  # s, the longest one plug-in run may take before it is stopped
TIME_LIMIT_ENV = "TDETSM_PLUGIN_TIME_LIMIT"  # overrides TIME_LIMIT (seconds > 0)
_HEADER = struct.Struct("<Q")


def time_limit() -> float:
    """The per-run time limit of a plug-in, s: TDETSM_PLUGIN_TIME_LIMIT, else TIME_LIMIT."""
    text = os.environ.get(TIME_LIMIT_ENV)
    if text is None:
        return TIME_LIMIT
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0:
        raise UserInputError(f"{TIME_LIMIT_ENV}={text!r}: must be a number of seconds > 0")
    return value


def describe(exc: BaseException) -> str:
    """``Type: message`` of any exception, one line, even where its ``str()`` raises."""
    try:
        text = str(exc)
    except BaseException as inner:  # a plug-in's __str__ is its own code
        text = f"(its message cannot be shown: str() raised {type(inner).__name__})"
    text = " ".join(text.split())
    if len(text) > 300:
        text = text[:300] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def send(stream, obj) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def _read_exact(fd: int, size: int) -> bytes | None:
    chunks, left = [], size
    while left:
        got = os.read(fd, left)
        if not got:
            return None
        chunks.append(got)
        left -= len(got)
    return b"".join(chunks)


def receive(fd: int):
    head = _read_exact(fd, _HEADER.size)
    if head is None:
        raise EOFError
    body = _read_exact(fd, _HEADER.unpack(head)[0])
    if body is None:
        raise EOFError
    return pickle.loads(body)


class WorkerDied(Exception):
    """The worker process ended or was stopped while it ran a request: why, in one line."""


def _why_ended(code: int | None) -> str:
    if code is None:
        return "its process stopped answering"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"its process was killed by {name}"
    return f"its process exited with status {code}"


class Worker:
    """One worker process and its channel."""

    def __init__(self):
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(  # -P: the installed tdetsm_cli, not one in the cwd
            [sys.executable, "-P", "-m", "tdetsm_cli.control.worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
            close_fds=True,
        )
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.fd = self.proc.stdout.fileno()

    def ask(self, request, timeout: float):
        """Send one request and wait for its reply; WorkerDied if the process ends first or
        takes longer than ``timeout`` seconds (then it is killed)."""
        try:
            send(self.proc.stdin, request)
        except (BrokenPipeError, OSError):
            self.kill()
            raise WorkerDied(_why_ended(self.proc.returncode)) from None
        with selectors.DefaultSelector() as sel:
            sel.register(self.fd, selectors.EVENT_READ)
            if not sel.select(timeout):
                self.kill()
                raise WorkerDied(
                    f"it ran longer than the time limit of {timeout:g} s ({TIME_LIMIT_ENV})"
                )
        try:
            return receive(self.fd)
        except (EOFError, OSError, pickle.UnpicklingError):
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(2.0)  # it is ending: its own status, not our kill's
            self.kill()
            raise WorkerDied(_why_ended(self.proc.returncode)) from None

    def kill(self) -> None:
        with contextlib.suppress(OSError):
            self.proc.kill()
        with contextlib.suppress(Exception):
            self.proc.wait(5)
        for stream in (self.proc.stdin, self.proc.stdout):
            with contextlib.suppress(Exception):
                stream.close()  # type: ignore[union-attr]

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None


# Every worker is started from this one thread, which lives as long as the process: a worker
# dies with the thread that started it (PR_SET_PDEATHSIG is the thread's, not the process's),
# so one started from a thread of run_all would be killed when that thread ends.
_SPAWNER = ThreadPoolExecutor(max_workers=1, thread_name_prefix="tdetsm-sandbox-spawner")


def _spawn() -> Worker:
    return _SPAWNER.submit(Worker).result()


class Pool:
    """Worker processes kept for the command's (or the script's) life, taken one per request
    and given back after it; one that died is dropped, and a new one started instead."""

    def __init__(self):
        self.idle: list[Worker] = []
        self.lock = threading.Lock()

    def take(self) -> Worker:
        with self.lock:
            while self.idle:
                w = self.idle.pop()
                if w.alive:
                    return w
                w.kill()
        return _spawn()

    def give_back(self, w: Worker) -> None:
        if w.alive:
            with self.lock:
                self.idle.append(w)

    def close(self) -> None:
        with self.lock:
            idle, self.idle = self.idle, []
        for w in idle:
            w.kill()


_POOL = Pool()
_busy: set[Worker] = set()


def shutdown() -> None:
    """Kill every worker (idle or busy): on exit, and on Ctrl-C or SIGTERM."""
    _POOL.close()
    for w in list(_busy):
        w.kill()


atexit.register(shutdown)  # a script's workers end with it too


def call(request, timeout: float | None = None):
    """One request on a worker of the pool: its reply, or WorkerDied."""
    w = _POOL.take()
    _busy.add(w)
    try:
        reply = w.ask(request, time_limit() if timeout is None else timeout)
    except WorkerDied:
        raise
    except BaseException:  # Ctrl-C or SIGTERM while it ran: it is not given back half-way
        w.kill()
        raise
    finally:
        _busy.discard(w)
    _POOL.give_back(w)
    return reply


def run_all(requests: list, workers: int, timeout: float | None = None) -> list:
    """Each request on a worker (up to ``workers`` at once), in order: its reply, or the
    WorkerDied that ended it."""
    limit = time_limit() if timeout is None else timeout
    out: list[Any] = [None] * len(requests)
    if workers <= 1 or len(requests) <= 1:
        for i, r in enumerate(requests):
            try:
                out[i] = call(r, limit)
            except WorkerDied as exc:
                out[i] = exc
        return out
    lock = threading.Lock()
    todo = list(range(len(requests)))

    def work() -> None:
        while True:
            with lock:
                if not todo:
                    return
                i = todo.pop(0)
            try:
                out[i] = call(requests[i], limit)
            except WorkerDied as exc:
                out[i] = exc

    threads = [threading.Thread(target=work, daemon=True) for _ in range(workers)]
    for t in threads:
        t.start()
    for t in threads:
        while t.is_alive():
            t.join(0.1)  # short waits: Ctrl-C reaches the main thread
    return out


def warning_filters() -> list:
    """The command's filters of the built-in warning classes (the CLI ignores
    RuntimeWarning), as a worker sets them for a run."""
    out = []
    for action, message, category, module, lineno in warnings.filters:
        if category.__module__ == "builtins":
            text, where = (getattr(x, "pattern", x) or "" for x in (message, module))
            out.append((action, text, category, where, lineno))
    return out
