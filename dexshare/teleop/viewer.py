"""``AsyncView``: draws the loop's frames on a :class:`~dexshare.viz.HandView` in a thread, newest frame first.

Each ``HandView.update`` on a live server is a few dozen ZeroMQ round trips to the meshcat process, which can
take longer than MediaPipe's share of a 30 Hz frame. The loop therefore hands
each frame to this drawer and goes on; the drawer always draws the *newest* frame it was given. A frame replaced
before it was drawn is counted in :attr:`AsyncView.replaced` (the viewer shows the latest state, at the rate it can
draw; the dataset records every frame regardless). Each frame is one batched request to the server
(:meth:`HandView.update`), and a browser tab too slow to take it gets none (:mod:`dexshare.viz.server`).

**The viewer takes the CPU the loop leaves.** The drawing thread, and the local meshcat server process it draws
on, run at a lower CPU priority than the loop (niceness + :data:`VIEW_NICENESS`, Linux; where the system refuses,
they keep the loop's): on a machine short of cores the view's rate drops before MediaPipe's or the loop's does.

**A viewer that disconnects** (the server does not answer, :class:`~dexshare.errors.ViewerServerError`) does not
stop the loop: the update is counted in :attr:`AsyncView.errors`, the view forgets what it sent (the next update
that the server takes redraws the whole frame), and the drawer goes on with the newest frame. Any other drawing
error (a bug, a malformed frame) is raised in the loop's thread at the next :meth:`submit` or at :meth:`close`,
never swallowed.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING

from dexshare.errors import ViewerServerError
from dexshare.hand._threads import lower_priority, own_niceness

if TYPE_CHECKING:
    from dexshare.viz.view import HandView, ViewFrame


#: Added to the niceness of the drawing thread and of the meshcat server process (see the module docstring).
VIEW_NICENESS = 5


class AsyncView:
    """Draws submitted frames on ``view`` in a daemon thread (see the module docstring)."""

    def __init__(self, view: HandView) -> None:
        self.view = view
        self.drawn = 0
        self.replaced = 0
        self.errors = 0
        self._pending: ViewFrame | None = None
        self._error: BaseException | None = None
        self._closed = False
        self._cond = threading.Condition()
        self._niceness = own_niceness() + VIEW_NICENESS
        server = getattr(view, "server", None)
        #: Whether the local meshcat server runs below the loop's priority (``None``: no local server).
        self.server_lowered = None if server is None else lower_priority(int(server.pid), self._niceness)
        self._thread = threading.Thread(target=self._run, name="dexshare-teleop-view", daemon=True)
        self._thread.start()

    def submit(self, frame: ViewFrame) -> None:
        """Hand over the newest frame (replacing one not drawn yet); re-raises a drawing error of the thread."""
        with self._cond:
            self._raise()
            if self._pending is not None:
                self.replaced += 1
            self._pending = frame
            self._cond.notify()

    def _raise(self) -> None:
        if self._error is not None:
            raise ViewerServerError(f"the teleop viewer stopped drawing: {self._error}") from self._error

    def _run(self) -> None:
        lower_priority(threading.get_native_id(), self._niceness)
        while True:
            with self._cond:
                while self._pending is None and not self._closed:
                    self._cond.wait()
                frame, self._pending = self._pending, None
                if frame is None:  # closed with nothing left to draw
                    return
            try:
                f = frame
                self.view.update(f.q_human, f.q_shared, f.keypoints, f.T_world_wrist, f.T_world_wrist_shared, f.objects)
            except ViewerServerError:  # the viewer went away: counted, and the next frame is tried in full
                self.view.forget_sent()
                with self._cond:
                    self.errors += 1
                continue
            except BaseException as exc:  # handed to the loop's thread
                with self._cond:
                    self._error = exc
                return
            with self._cond:
                self.drawn += 1

    def close(self, timeout: float = 10.0) -> None:
        """Draw the last pending frame, stop the thread; raise a drawing error if there was one."""
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout)
        with self._cond:
            self._raise()
