"""How gist time maps to simulated time: the policy's tick, time scale, hold and stroke, and the
limits on ticks, simulation steps and the model's timestep that keep an execution trustworthy."""

from __future__ import annotations

from dataclasses import dataclass

from gist_sim import validate
from gist_sim.errors import GistSimError

DEFAULT_TICK_S = 0.02
#: Seconds the hand holds its last targets after the stroke before the cap is read. At 0.2 s caps
#: 2 and 3 were still turning back (cap 3's +89.2 became +53.2 two seconds later); refined for the
#: angle 1.2 s after the stroke, the turn stays (docs/transfer.md, "Does the cap stay turned?").
DEFAULT_HOLD_S = 1.2
#: The executed stroke: 1 s, the paper's twist (the demonstrations' 90 degree strokes take 0.5-1.5 s).
DEFAULT_STROKE_S = 1.0

#: Timing ranges: tick (s), time scale, hold (s). They bound the tick count of any gist.
TICK_RANGE_S: tuple[float, float] = (1e-4, 1.0)
TIME_SCALE_RANGE: tuple[float, float] = (1e-2, 100.0)
MAX_HOLD_S = 60.0
STROKE_RANGE_S: tuple[float, float] = (0.05, 60.0)
#: Most control ticks, and simulation steps, one execution may take (about 5.5 h at 20 ms ticks and
#: 2 ms steps): the control array (steps x actuators, float64) stays under 1.6 GB for 20 actuators.
MAX_TICKS = 1_000_000
MAX_SIM_STEPS = 10_000_000


@dataclass(frozen=True)
class PolicyTiming:
    """How gist time maps to simulated time.

    The policy executes the gist's stroke of `stroke_s` (`stroke_gist`); `time_scale`
    stretches the executed gist's duration; every `tick_s` the targets take one step; after
    the gist the hand holds its last targets (idle, motion 9) for `hold_s`, so that the
    measured cap angle is the one the grasp keeps, not a transient (`gist_sim.hold` checks it).
    """

    tick_s: float = DEFAULT_TICK_S
    time_scale: float = 1.0
    hold_s: float = DEFAULT_HOLD_S
    stroke_s: float = DEFAULT_STROKE_S

    def __post_init__(self) -> None:
        validate.number(self.tick_s, "tick_s", *TICK_RANGE_S, unit="s")
        validate.number(self.time_scale, "time_scale", *TIME_SCALE_RANGE)
        validate.number(self.hold_s, "hold_s", 0.0, MAX_HOLD_S, unit="s")
        validate.number(self.stroke_s, "stroke_s", *STROKE_RANGE_S, unit="s")
        # The hold is whole ticks: rounded, 0.01 s at 20 ms ticks held nothing (the cap read mid-turn).
        ticks = round(self.hold_s / self.tick_s)
        if abs(ticks * self.tick_s - self.hold_s) > 1e-6 * self.tick_s:
            raise GistSimError(
                f"a hold of {self.hold_s:g} s (hold_s, --hold) is not a whole number of the policy's "
                f"{self.tick_s:g} s ticks; use a multiple of {self.tick_s:g} s"
            )
        if self.stroke_s < self.tick_s:  # one tick, then, of however long a tick is
            raise GistSimError(f"stroke_s {self.stroke_s:g} s is shorter than a tick ({self.tick_s:g} s)")


#: The default timing (20 ms ticks, real time, 1 s stroke, 1.2 s hold).
DEFAULT_TIMING = PolicyTiming()

#: Simulation timesteps a policy may run at. MuJoCo steps nothing at 0 and integrates backwards
#: below it. The scenes use 2 ms; cap 3's committed policy turns the cap 88 deg at 10 ms, 85 at
#: 20 ms, and 375 deg at 50 ms with no warning and nothing out of bounds, so beyond 10 ms the
#: numbers are not trusted.
TIMESTEP_RANGE_S = (1e-5, 0.01)


def check_timestep(timestep: float, where: str = "the model's opt.timestep") -> float:
    """`timestep` if it is finite and in `TIMESTEP_RANGE_S`, else a one-line `GistSimError`."""
    return validate.number(timestep, where, *TIMESTEP_RANGE_S, unit="s", error=GistSimError)


def steps_per_tick(tick_s: float, timestep: float) -> int:
    """Simulation steps of one tick: `tick_s` must be a whole number (>= 1) of the model's
    timestep, else a one-line `GistSimError`. Rounding it instead made a 3 ms tick on the 2 ms
    scenes last 4 ms: the stroke, the hold and every time read from the ticks came out wrong."""
    steps = round(tick_s / check_timestep(timestep))
    if steps < 1 or abs(steps * timestep - tick_s) > 1e-6 * tick_s:
        raise GistSimError(
            f"a tick of {tick_s:g} s is not a whole number of the model's {timestep:g} s steps; "
            f"use a multiple of {timestep:g} s for tick_s"
        )
    return steps
