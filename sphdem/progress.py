"""Progress of a run: a bar on a terminal, plain lines otherwise (logs, CI).

The line ticks on wall time, not on output events: :meth:`Progress.watch` polls the
simulation's clock from a thread while the run loop waits in one long ``advance``.
"""
from __future__ import annotations

import sys
import threading
import time as _time


class Progress:
    """Reports simulated time, steps/s and the estimated time left.

    On a TTY the line is redrawn at most every ``tty_every`` seconds; otherwise a plain line
    is printed every ``log_every`` seconds of wall time. :meth:`finish` ends with one line
    that gives the wall time taken (printed once, whatever was printed before it).
    """

    def __init__(self, end_time: float, start_time: float = 0.0, start_step: int = 0, stream=None,
                 log_every: float = 15.0, tty_every: float = 0.5, label: str = ""):
        self.end_time = end_time
        self.stream = stream if stream is not None else sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.every = tty_every if self.tty else log_every
        self.label = f"{label}: " if label else ""
        self.t0_wall = _time.perf_counter()
        self.t0_sim = start_time
        self.step0 = start_step
        self._last = _time.perf_counter()  # the first line comes one period after the start
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._watcher: threading.Thread | None = None
        self._finished = False

    def _line(self, t: float, step: int, final: bool = False) -> str:
        wall = _time.perf_counter() - self.t0_wall
        steps_s = (step - self.step0) / wall if wall > 0 else 0.0
        frac = min(max(t / self.end_time, 0.0), 1.0) if self.end_time > 0 else 1.0
        head = (f"{self.label}t = {t:.4g} / {self.end_time:.4g} s ({100 * frac:5.1f}%), step {step}, "
                f"{steps_s:.1f} steps/s, ")
        if final:
            return head + f"{wall:.1f} s wall"
        done = (t - self.t0_sim) / max(self.end_time - self.t0_sim, 1e-300)
        if done <= 0:
            return head + "ETA ? s"
        return head + f"ETA {max(0.0, wall * (1 - done) / done):.0f} s"

    def update(self, t: float, step: int) -> None:
        """Show (t, step) if a period has passed since the last line; the end is left to :meth:`finish`."""
        with self._lock:
            now = _time.perf_counter()
            if self._finished or now - self._last < self.every or t >= self.end_time:
                return
            self._last = now
            self._show(self._line(t, step), t)

    def _show(self, line: str, t: float) -> None:
        if self.tty:
            frac = min(max(t / self.end_time, 0.0), 1.0) if self.end_time > 0 else 1.0
            bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
            self.stream.write(f"\r[{bar}] {line}\033[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def watch(self, clock, poll: float = 0.25) -> None:
        """Tick from a thread: ``clock()`` gives (t, step), read every ``poll`` s until :meth:`finish`.
        ``clock`` must only read plain numbers the simulation keeps on the host (no device calls)."""
        def loop():
            while not self._stop.wait(poll):
                try:
                    now = clock()
                except Exception:  # an engine closing under the reader: no tick this time
                    continue
                self.update(*now)

        self._watcher = threading.Thread(target=loop, name="sphdem-progress", daemon=True)
        self._watcher.start()

    def finish(self, t: float, step: int) -> None:
        """The last line (once): where the run ended and the wall time it took."""
        self._stop.set()
        if self._watcher is not None:
            self._watcher.join()
        with self._lock:
            if self._finished:
                return
            self._finished = True
            self._show(self._line(t, step, final=True), t)
            if self.tty:
                self.stream.write("\n")
                self.stream.flush()
