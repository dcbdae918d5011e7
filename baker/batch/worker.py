"""A local batch worker: ``python -m baker.batch.worker IN_FD OUT_FD`` (internal).

A fresh interpreter running this module, never a re-import of the caller's
main module (what multiprocessing's spawn does), so ``run_batch`` works from
any script, from ``python -c`` and from stdin.  Messages are pickles framed
by :class:`multiprocessing.connection.Connection` on two inherited pipes:
first the parent's ``sys.path`` (so a task from the caller's own modules
unpickles), then ``(task, job, key)`` per job, answered by its report; None
or a closed pipe ends the worker.  The worker dies with its parent
(baker/lifeline.py), so a killed batch leaves no process that could write.
"""

from __future__ import annotations

import pickle
import signal
import sys
from multiprocessing.connection import Connection


def _serve(inbox: Connection, outbox: Connection) -> None:
    for path in inbox.recv():
        if path not in sys.path:
            sys.path.append(path)  # after ours: the caller's folders never shadow baker
    while True:
        try:
            data = inbox.recv_bytes()
        except (EOFError, OSError):
            return
        try:
            msg = pickle.loads(data)
        except Exception as exc:  # noqa: BLE001 - e.g. a task defined in __main__
            outbox.send({"worker_error": f"cannot unpickle the job's task: "
                                         f"{type(exc).__name__}: {exc}"})
            continue
        if msg is None:
            return
        task, job, key = msg
        outbox.send(task(job, key))


def main(argv: list[str]) -> int:
    from ..lifeline import die_with_parent

    die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    inbox = Connection(int(argv[0]), writable=False)
    outbox = Connection(int(argv[1]), readable=False)
    try:
        _serve(inbox, outbox)
    except (BrokenPipeError, EOFError):  # the parent went away
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
