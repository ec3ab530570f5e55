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
    """

    exit_code = 3

    def __init__(self, reason: str, time: float, step: int, particles: list[dict]):
        self.reason = reason
        self.time = time
        self.step = step
        self.particles = particles
        lines = [f"run stopped at t = {time:.6g} s (step {step}): {reason}"]
        for p in particles[:10]:
            pos = ", ".join(f"{c:.4g}" for c in p["position"])
            extra = "".join(f", {k} = {v:.6g}" for k, v in p.items() if k not in ("id", "position"))
            lines.append(f"  particle id {p['id']} at ({pos}) m{extra}")
        if len(particles) > 10:
            lines.append(f"  ... and {len(particles) - 10} more")
        super().__init__("\n".join(lines))

    def __reduce__(self):  # pickled whole: raised in a worker process, re-raised in the caller
        return (type(self), (self.reason, self.time, self.step, self.particles))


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
