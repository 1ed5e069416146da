"""Reading a child process's output line by line without blocking the test on it."""

from __future__ import annotations

import queue
import threading


def line_queue(stream) -> queue.Queue:
    """The lines of ``stream`` as they come, then ``None`` at its end; a daemon thread reads it,
    so a test can wait with a timeout on a child that may hang."""
    q: queue.Queue = queue.Queue()

    def pump():
        for line in stream:
            q.put(line)
        q.put(None)

    threading.Thread(target=pump, daemon=True).start()
    return q
