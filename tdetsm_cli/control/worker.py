"""The worker process of sandbox.py: where a plug-in's code runs (``python -m
tdetsm_cli.control.worker``).

It reads requests on stdin and replies on a copy of its original fd 1 (sandbox.py's framing);
fd 1 itself becomes fd 2, so what a plug-in prints goes to the command's stderr.  It ignores
SIGINT, dies with its parent, and answers two requests: ``inspect`` (what a plug-in takes)
and ``run`` (one run, prepared by engines.prepare as in the command's own process).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable
from typing import Any

from ..errors import PluginError, SimulationDiverged, TdetsmError
from ..loop.engines import prepare
from . import plugins
from .sandbox import describe, receive, send


def _die_with_parent() -> None:
    """The worker ends when its parent does: PR_SET_PDEATHSIG where Linux has it (fired when
    the parent's thread that started it ends: the spawner thread, which lives as long as the
    parent), and a watchdog thread that sees the parent change."""
    parent = os.getppid()
    with contextlib.suppress(Exception):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the parent left before prctl took
        os._exit(0)

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def _inspect(payload: tuple[str, str]) -> dict:
    """What a plug-in takes (plugins.signature) and its TUNABLE declaration (None where it
    has none; its repr where it does not pickle, which the declaration check then refuses)."""
    spec, folder = payload
    os.chdir(folder)
    factory = plugins.resolve(spec).factory
    tunable = getattr(factory, "TUNABLE", None)
    try:
        pickle.dumps(tunable)
    except Exception:
        tunable = repr(tunable)
    return {**plugins.signature(factory), "tunable": tunable}


def _run(payload: tuple) -> Any:
    """One run: its result, or its SimulationDiverged or PluginError (returned, not raised),
    stamped with the engine that ran it."""
    sc, spec, seed, profile, engine, folder, filters = payload
    os.chdir(folder)
    _warn_as(filters)
    try:
        p = prepare(sc, spec, seed, profile, engine)
        result = p.run()
    except (SimulationDiverged, PluginError) as exc:
        return exc
    except TdetsmError:
        raise
    except BaseException as exc:  # whatever the plug-in raised
        return PluginError(f"controller {spec!r}: raised {describe(exc)}")
    if not isinstance(result, SimulationDiverged):
        result.engine, result.workers = p.engine, "processes"
    return result


def _warn_as(filters: list) -> None:
    """The command's warning filters (sandbox.warning_filters), set for a run."""
    warnings.resetwarnings()
    for action, text, category, where, lineno in reversed(filters):
        warnings.filterwarnings(action, text, category, where, lineno)


HANDLERS: dict[str, Callable] = {"inspect": _inspect, "run": _run}


def serve() -> None:
    """The worker: requests in on stdin, replies out on a copy of the original fd 1; fd 1
    itself becomes fd 2, so what a plug-in prints goes to the command's stderr."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    channel = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    source = sys.stdin.buffer.fileno()
    while True:
        try:
            kind, payload = receive(source)
        except EOFError:
            break
        try:
            reply = ("ok", HANDLERS[kind](payload))
        except BaseException as exc:  # the plug-in's failure, whatever it is
            reply = ("error", _picklable(exc))
        try:
            send(channel, reply)
        except Exception as exc:  # a reply that does not pickle: say so instead
            send(channel, ("error", RuntimeError(f"its result cannot be sent: {describe(exc)}")))
    os._exit(0)  # a plug-in's threads do not keep the worker alive


def _picklable(exc: BaseException) -> BaseException:
    if isinstance(exc, TdetsmError):
        try:
            pickle.dumps(exc)
            return exc
        except Exception:
            pass
    return RuntimeError(describe(exc))


if __name__ == "__main__":
    serve()
