"""Errors a user can cause and fix: they end the CLI with one message and exit code 2."""


class InputError(Exception):
    """Bad input (case file, LIGGGHTS script, command line): one message, exit code 2.

    The message names what is wrong (a key, a file, an option) and why.
    """

    exit_code = 2


class CaseError(InputError):
    """A case-file key that is unknown, of the wrong type, or has an impossible value."""

    def __init__(self, key: str, reason: str, source: str | None = None):
        self.key = key
        self.reason = reason
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key}: {reason}")

    def __reduce__(self):  # pickled whole: raised in a worker process, re-raised in the caller
        return (type(self), (self.key, self.reason, self.source))

    def with_source(self, source: str) -> "CaseError":
        return CaseError(self.key, self.reason, source)


class SimulationAborted(RuntimeError):
    """A run stopped because the solution became unphysical (NaN, escape, density bounds).

    Carries which particles, where and when, so a user can find the cause; what was
    computed up to that moment has already been written.

    ``time`` and ``step`` are where the run stopped: the state the last frame holds (the run
    loop writes it at the simulation's time). A solver that checks only every few steps may
    have seen the first fault earlier: ``first_time`` (None: at ``time``). ``reports`` is how
    many reports the solver counted in all (None: one per entry of ``particles``), of which
    ``particles`` are those it kept; a particle that stays unphysical is reported at each step.
    """

    exit_code = 3
    LISTED = 10  #: particles named in the message (all of them are in ``particles``)

    def __init__(self, reason: str, time: float, step: int, particles: list[dict],
                 first_time: float | None = None, reports: int | None = None):
        self.reason = reason
        self.time = time
        self.step = step
        self.particles = particles
        self.first_time = first_time
        self.reports = reports
        super().__init__("\n".join([f"run stopped at t = {time:.6g} s (step {step}): {reason}"]
                                   + self._summary() + self._listing()))

    def _summary(self) -> list[str]:
        parts = []
        if self.first_time is not None and self.first_time != self.time:
            parts.append(f"first fault at t = {self.first_time:.6g} s")
        kept = len(self.particles)
        if self.reports is not None and self.reports != kept:
            parts.append(f"{self.reports} reports in all (a particle is reported at every step it stays so), "
                         f"the first {kept} kept")
        if kept > self.LISTED:
            parts.append(f"{self.LISTED} of the {kept} listed")
        return [f"  {'; '.join(parts)}:"] if parts else []

    def _listing(self) -> list[str]:
        lines = []
        for p in self.particles[: self.LISTED]:
            pos = ", ".join(f"{c:.4g}" for c in p["position"])
            extra = "".join(f", {k} = {v:.6g}" for k, v in p.items() if k not in ("id", "position"))
            lines.append(f"  particle id {p['id']} at ({pos}) m{extra}")
        if len(self.particles) > self.LISTED:
            lines.append(f"  ... and {len(self.particles) - self.LISTED} more kept")
        return lines

    def __reduce__(self):  # pickled whole: raised in a worker process, re-raised in the caller
        return (type(self), (self.reason, self.time, self.step, self.particles, self.first_time, self.reports))


class EngineFailure(RuntimeError):
    """An engine died or failed while running (a LIGGGHTS rank killed or erroring, a Warp or CUDA
    error such as out of memory on the card): exit code 4.

    ``engine`` names it ("LIGGGHTS", "Warp DEM", "SPH on cuda:0"), ``detail`` is the engine's own
    last error text, ``log`` its log file if it has one; ``step`` and ``time`` say when (the run's
    SPH or DEM step and simulated time, None where not known). The run loop adds what was kept in
    the output folder and the command that continues the run (``kept``).
    """

    exit_code = 4

    def __init__(self, engine: str, detail: str, step: int | None = None, time: float | None = None,
                 log: str | None = None, kept: str | None = None):
        self.engine, self.detail, self.step, self.time, self.log, self.kept = engine, detail, step, time, log, kept
        when = f" at step {step}" if step is not None else ""
        when += f", t = {time:.6g} s" if time is not None else ""
        lines = [f"{engine} failed{when}: {detail}"]
        if log:
            lines.append(f"  its log: {log}")
        if kept:
            lines.append(f"  {kept}")
        super().__init__("\n".join(lines))

    def __reduce__(self):  # pickled whole: raised in a worker process, re-raised in the caller
        return (type(self), (self.engine, self.detail, self.step, self.time, self.log, self.kept))

    def with_kept(self, kept: str) -> "EngineFailure":
        return EngineFailure(self.engine, self.detail, self.step, self.time, self.log, kept)


#: how Warp words a failed allocation, copy, graph launch or synchronisation on a device (its
#: RuntimeError texts); a kernel that fails on a CUDA device surfaces at the next copy or
#: synchronisation, as one of these
WARP_DEVICE_ERRORS = ("Failed to allocate", "Failed to synchronize", "Warp copy error", "Graph launch error",
                      "CUDA error")


def raise_if_device_error(exc: BaseException, engine: str, step: int | None = None,
                          time: float | None = None) -> None:
    """Raise EngineFailure from ``exc`` when it is Warp's error for a failing device (out of memory,
    a failed kernel launch); otherwise return, and the caller re-raises ``exc`` as it is.

    ``step`` and ``time`` are the last the engine knows of (its last synchronisation).
    """
    text = str(exc)
    if isinstance(exc, EngineFailure) or not isinstance(exc, RuntimeError) or not text.startswith(WARP_DEVICE_ERRORS):
        return
    hint = ("out of memory on the device: use fewer particles (a larger dp or sphere radius) or a device with "
            "more free memory" if text.startswith("Failed to allocate") else
            "a kernel failed on the device (Warp prints CUDA's own error above)")
    raise EngineFailure(engine, f"{hint}; Warp said: {text}", step, time) from exc
