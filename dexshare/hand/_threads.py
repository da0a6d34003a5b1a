"""A bounded background-thread prefetcher (constant memory: at most ``size`` items wait in its queue)."""

from __future__ import annotations

import os
import queue
import threading
from collections.abc import Iterator
from typing import Any


def own_niceness() -> int:
    """The calling thread's niceness (0 where the system does not say)."""
    try:
        return os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    except (OSError, AttributeError):
        return 0


def lower_priority(native_id: int, niceness: int) -> bool:
    """Raise the niceness of thread or process ``native_id`` to at least ``niceness`` (at most 19, Linux).

    Whether it is now that low: ``False`` where the system does not allow it (the thread keeps its priority).
    Used so that the live loop's viewer takes only the CPU that the loop leaves.
    """
    target = min(niceness, 19)
    try:
        if os.getpriority(os.PRIO_PROCESS, native_id) < target:
            os.setpriority(os.PRIO_PROCESS, native_id, target)
        return os.getpriority(os.PRIO_PROCESS, native_id) >= target
    except (OSError, AttributeError):
        return False


class Prefetch:
    """Runs an iterator in a background thread, ``size`` items ahead, and yields its items in order.

    An exception raised by the iterator is re-raised in the consuming thread; :meth:`close` stops the thread.
    Used to overlap decoding with inference, and inference with retargeting (the C++ work of OpenCV and MediaPipe
    runs without the GIL).
    """

    _END = object()

    def __init__(self, it: Iterator[Any], size: int, name: str = "dexshare-prefetch") -> None:
        self._it = it
        self._q: queue.Queue[Any] = queue.Queue(maxsize=size)
        self._stop = threading.Event()
        self._ended = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _put(self, item: Any) -> bool:
        while not self._stop.is_set():
            try:
                self._q.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _run(self) -> None:
        try:
            for item in self._it:
                if not self._put(item):
                    return
        except BaseException as exc:
            self._put(exc)
            return
        self._put(self._END)

    def __iter__(self) -> Iterator[Any]:
        while True:
            item = self._q.get()
            if item is self._END:
                return
            if isinstance(item, BaseException):
                raise item
            yield item

    def get(self, timeout: float | None) -> tuple[bool, Any]:
        """``(True, the next item)``, or ``(False, None)`` when none came within ``timeout`` [s] (``None``: wait).

        Raises:
            StopIteration: the iterator has ended (again at every later call).
            BaseException: what the iterator raised.

        """
        if self._ended:
            raise StopIteration
        try:
            item = self._q.get(timeout=None if timeout is None else max(timeout, 0.0))
        except queue.Empty:
            return False, None
        if item is self._END:
            self._ended = True
            raise StopIteration
        if isinstance(item, BaseException):
            self._ended = True
            raise item
        return True, item

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        close = getattr(self._it, "close", None)
        if close is not None and not self._thread.is_alive():
            close()
