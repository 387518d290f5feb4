"""Independent pieces of one computation in order, a second process working one piece ahead.

:func:`in_order` yields ``fn(*args)`` for each job in turn, as a loop would. Where the machine has
a second core, a helper process (a fresh interpreter that imports only ``fn``'s module, not the
caller's JAX program) computes every other job while this process computes the one before it;
the caller may stop after any result (the helper is then killed, its work dropped). The helper
runs the same code on the same pickled inputs, so each result is the one the loop gives, bit for
bit; where the helper cannot start or fails, this process computes the job itself.

The procedure's leg fit uses it for the numbers of turns it searches one by one
(:func:`jaxarrival.procedure.fit.fit_legs`).
"""

from __future__ import annotations

import importlib
import json
import os
import pickle
import subprocess
import sys
import threading

_FAILED = object()
_START = ("import json, sys; sys.path[:] = json.loads(sys.argv[1]); import jaxarrival.procedure.ahead as a; "
          "sys.exit(1) if a.__file__ != sys.argv[2] else a.serve()")
"""The helper's program: this process's import path, then :func:`serve` of this same file."""


def cores() -> int:
    """The processors this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


class _Helper:
    """A second interpreter running :func:`serve`: jobs in on stdin, results out on stdout."""

    def __init__(self, proc: subprocess.Popen):
        self._proc = proc

    @classmethod
    def start(cls) -> _Helper | None:
        if not sys.executable:
            return None
        try:  # the helper imports from this process's sys.path, and checks it found this file
            proc = subprocess.Popen([sys.executable, "-c", _START, json.dumps(sys.path), __file__],
                                    stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        except OSError:
            return None
        return cls(proc)

    def send(self, fn, args) -> bool:
        """Give the helper ``fn(*args)``; written from a thread, so that a job larger than the
        pipe does not wait for the helper to start reading."""
        try:
            blob = pickle.dumps((fn.__module__, fn.__qualname__, args), protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError):
            return False

        def write():
            try:
                self._proc.stdin.write(blob)
                self._proc.stdin.flush()
            except (OSError, ValueError):
                pass  # the helper is gone: receive() says so

        threading.Thread(target=write, daemon=True).start()
        return True

    def receive(self):
        """The result of the job sent, or _FAILED."""
        try:
            ok, value = pickle.load(self._proc.stdout)
        except Exception:  # noqa: BLE001 - a helper that died or wrote something else
            return _FAILED
        return value if ok else _FAILED

    def stop(self) -> None:
        self._proc.kill()
        self._proc.wait()
        for pipe in (self._proc.stdin, self._proc.stdout):
            try:
                pipe.close()
            except OSError:
                pass


def serve() -> None:
    """The helper's loop: (module, function, args) in, (True, result) or (False, why) out."""
    inp, out = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # nothing else may write into the results' stream
    while True:
        try:
            name, qual, args = pickle.load(inp)
        except EOFError:
            return
        try:
            fn = importlib.import_module(name)
            for part in qual.split("."):
                fn = getattr(fn, part)
            reply = (True, fn(*args))
        except Exception as err:  # noqa: BLE001 - the caller computes the job itself
            reply = (False, repr(err))
        pickle.dump(reply, out, protocol=pickle.HIGHEST_PROTOCOL)
        out.flush()


def in_order(fn, jobs, helper: bool = True):
    """``fn(*args)`` for each args of ``jobs`` (a list), in order (module docstring).

    Args:
        fn: a module-level function of picklable arguments and result.
        helper: False computes every job here (the reference the helper's results equal).
    """
    jobs = list(jobs)
    aide = _Helper.start() if helper and len(jobs) > 1 and cores() > 1 else None
    try:
        i = 0
        while i < len(jobs):
            ahead = aide is not None and i + 1 < len(jobs) and aide.send(fn, jobs[i + 1])
            yield fn(*jobs[i])
            if ahead:
                got = aide.receive()
                if got is _FAILED:
                    aide.stop()
                    aide = None
                    got = fn(*jobs[i + 1])
                yield got
                i += 2
            else:
                i += 1
    finally:
        if aide is not None:
            aide.stop()
