"""Changing γ while the loop runs: :class:`LiveRatio` and :class:`StdinCommands`.

:class:`LiveRatio` is a control-ratio policy driven by typed commands; :class:`StdinCommands` is a thread that
reads those commands from a text stream (the terminal's stdin).

Commands, one per line (surrounding spaces ignored, case-insensitive):

- a number in [0, 1] (``0.5``): manual γ at that value (out of range is refused, never clipped);
- ``+`` / ``-``: manual γ up / down by ``step`` (0.1; refused if it would leave [0, 1]);
- ``auto``: the adaptive ratio (γ from the angle between a_h and a_s; needs an agent);
- ``h`` / ``human``: γ = 0 (the human alone) at once;
- ``q`` / ``quit``: stop the session at the next frame (the episode is recorded as it stands).

Without an agent only γ = 0 is allowed: any command asking for more is refused with
:class:`~dexshare.errors.AgentRequiredError` (there is nothing to share control with). A refused command leaves γ
as it was and is reported (stderr for :class:`StdinCommands`); it does not stop the session.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import IO, Any

from dexshare.blend.base import check_gamma
from dexshare.blend.ratio import AdaptiveRatio, ControlRatio, ManualRatio, RatioUpdate
from dexshare.errors import AgentRequiredError, GammaCommandError, InvalidFieldError, InvalidGammaError

COMMANDS = ("<number in [0, 1]>", "+", "-", "auto", "h", "q")


@dataclass(frozen=True)
class CommandResult:
    """What one typed command did.

    Attributes:
        command: the text as typed (stripped).
        mode: ``manual`` or ``auto`` after the command.
        gamma: γ after the command (for ``auto``: the adaptive ratio's current value).
        stop: the command asks the session to stop.

    """

    command: str
    mode: str
    gamma: float
    stop: bool = False


class LiveRatio(ControlRatio):
    """A control-ratio policy changed at run time by :meth:`command` (thread-safe; see the module docstring).

    Args:
        initial: a number in [0, 1] (manual mode) or ``"auto"`` (adaptive mode).
        adaptive: the adaptive policy for ``auto`` (default :meth:`AdaptiveRatio.for_hand`-like, built by the caller).
        agent_available: whether an agent shares control; without one only γ = 0 is accepted.
        step: the change of ``+`` / ``-``.

    Raises:
        AgentRequiredError: ``initial`` asks for γ > 0 or ``auto`` without an agent.
        InvalidGammaError: ``initial`` is a number outside [0, 1].

    """

    def __init__(
        self,
        initial: float | str = 0.0,
        *,
        adaptive: AdaptiveRatio | None = None,
        agent_available: bool = False,
        step: float = 0.1,
    ) -> None:
        if not (isinstance(step, (int, float)) and 0.0 < step <= 1.0):
            raise InvalidFieldError("step", step, "a number in (0, 1]")
        self.step = float(step)
        self.agent_available = bool(agent_available)
        self._adaptive = adaptive if adaptive is not None else AdaptiveRatio(0.5)
        self._manual = ManualRatio(0.0)
        self._lock = threading.Lock()
        self._mode = "manual"
        self._stop = threading.Event()
        self.history: list[CommandResult] = []
        text = str(initial).strip().lower()
        if text == "auto":
            if not self.agent_available:
                raise AgentRequiredError("auto")
            self._mode = "auto"
        else:
            g = float(check_gamma(initial if not isinstance(initial, str) else _number(initial), 1))
            if g > 0.0 and not self.agent_available:
                raise AgentRequiredError(g)
            self._manual.set(g)

    @property
    def mode(self) -> str:
        """``manual`` or ``auto``."""
        with self._lock:
            return self._mode

    @property
    def gamma(self) -> float:
        """γ for the next blend."""
        with self._lock:
            return self._adaptive.gamma if self._mode == "auto" else self._manual.gamma

    @property
    def stop_requested(self) -> bool:
        """Whether a ``q`` command asked the session to stop."""
        return self._stop.is_set()

    def update(self, a_h: Any, a_s: Any) -> RatioUpdate:
        """In ``auto`` mode, the adaptive policy's update; in manual mode γ stays as set."""
        with self._lock:
            auto = self._mode == "auto"
        if auto:
            return self._adaptive.update(a_h, a_s)
        return RatioUpdate(self._manual.gamma, {"mode": "manual"})

    def reset(self) -> None:
        """Start of an episode: the adaptive policy restarts from its initial value (manual γ is kept)."""
        self._adaptive.reset()

    def command(self, text: str) -> CommandResult:
        """Apply one typed command (see the module docstring) and return what it did.

        Raises:
            GammaCommandError: not a command, or ``+`` / ``-`` would leave [0, 1].
            AgentRequiredError: the command asks for γ > 0 (or ``auto``) without an agent.
            InvalidGammaError: a number outside [0, 1].

        """
        cmd = str(text).strip().lower()
        if cmd in ("q", "quit", "exit"):
            self._stop.set()
            return self._done(cmd, stop=True)
        if cmd in ("h", "human"):
            with self._lock:
                self._mode = "manual"
                self._manual.set(0.0)
            return self._done(cmd)
        if cmd == "auto":
            if not self.agent_available:
                raise AgentRequiredError("auto")
            with self._lock:
                self._mode = "auto"
            return self._done(cmd)
        if cmd in ("+", "-"):
            with self._lock:
                base = self._adaptive.gamma if self._mode == "auto" else self._manual.gamma
                g = base + (self.step if cmd == "+" else -self.step)
                g = round(g, 9)  # 0.1 + 0.2 style rounding must not refuse a step that lands on 0 or 1
                if not 0.0 <= g <= 1.0:
                    raise GammaCommandError(cmd, f"gamma {base:g} {cmd} {self.step:g} leaves [0, 1]", COMMANDS)
                if g > 0.0 and not self.agent_available:
                    raise AgentRequiredError(g)
                self._mode = "manual"
                self._manual.set(g)
            return self._done(cmd)
        try:
            value = float(cmd)
        except ValueError:
            raise GammaCommandError(cmd, "not a command", COMMANDS) from None
        g = float(check_gamma(value, 1))
        if g > 0.0 and not self.agent_available:
            raise AgentRequiredError(g)
        with self._lock:
            self._mode = "manual"
            self._manual.set(g)
        return self._done(cmd)

    def _done(self, cmd: str, stop: bool = False) -> CommandResult:
        result = CommandResult(cmd, self.mode, self.gamma, stop)
        self.history.append(result)
        return result


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InvalidGammaError(text, expected="a number in [0, 1] or 'auto'") from None


class StdinCommands:
    """Reads :class:`LiveRatio` commands from ``stream`` (default ``sys.stdin``), one per line, in a daemon thread.

    Each applied command is reported through ``report`` (default: a line on stderr); a refused one too, with the
    error's message, and γ stays as it was. The thread ends at the end of the stream or after ``q``.
    """

    def __init__(
        self,
        ratio: LiveRatio,
        stream: IO[str] | None = None,
        report: Callable[[str], None] | None = None,
    ) -> None:
        self.ratio = ratio
        self.stream = stream if stream is not None else sys.stdin
        self.report = report or _stderr
        self.applied: list[CommandResult] = []
        self.refused: list[tuple[str, str]] = []
        self._thread = threading.Thread(target=self._run, name="dexshare-gamma-commands", daemon=True)

    def start(self) -> StdinCommands:
        """Start reading."""
        self._thread.start()
        return self

    def _run(self) -> None:
        from dexshare.errors import DexshareError

        for line in self.stream:
            if not line.strip():
                continue
            try:
                result = self.ratio.command(line)
            except DexshareError as exc:
                self.refused.append((line.strip(), str(exc)))
                self.report(f"refused: {exc}")
                continue
            self.applied.append(result)
            self.report(f"gamma {result.gamma:.3f} ({result.mode})" + (" - stopping" if result.stop else ""))
            if result.stop:
                return


def _stderr(text: str) -> None:
    sys.stderr.write(f"[teleop] {text}\n")
    sys.stderr.flush()


class SoftInterrupt:
    """While active (in the main thread): the first SIGINT or SIGTERM sets :attr:`requested`, a second raises.

    The second raises KeyboardInterrupt; a service manager's SIGTERM ends the episode as Ctrl-C does.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> SoftInterrupt:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
            self._installed = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self._installed:
            import signal

            for s, previous in self._previous.items():
                signal.signal(s, previous)
