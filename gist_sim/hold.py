"""Does the cap stay where the replay leaves it? The replay's policy, its last targets held longer.

A replay (and every refinement) reports the cap angle at the end of the executed gist and its
`PolicyTiming.hold_s` hold (1.2 s by default): the angle the refiner tunes and certification
judges. `hold_study` runs the same policy through the cap environment's gist agent (exactly the
replay, `gist_sim.env.GistAgent`) and keeps holding the last targets until the last of
`marks_s` (seconds after the replay's end), reporting the angle, its speed and the digits on the
cap at the end of the replay and at each mark: whether the grasp keeps the turn or the cap winds
back or slips.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

from gist_sim import validate
from gist_sim.env import GistAgent, cap_environment
from gist_sim.glove import FINGERS

#: Seconds after the replay's end at which `hold_study` reports the cap (0: the replay's own angle).
HOLD_MARKS_S = (0.0, 0.3, 1.0, 2.0)
#: The longest extra hold asked for (a minute of simulated time: 3,000 ticks).
MAX_EXTRA_S = 60.0


@dataclass(frozen=True)
class HoldPoint:
    """The cap `after_s` seconds after the replay's end."""

    after_s: float
    rotation_deg: float
    speed_deg_s: float
    digits: tuple[str, ...]  # digits whose distal link touches the cap


@dataclass(frozen=True)
class HoldReport:
    """One policy's cap angle over an extended hold (`points[0]` is the replay's own result)."""

    cap: int | None
    cap_diameter_mm: float
    replay_s: float  # the replay's simulated duration: the gist and its hold
    points: tuple[HoldPoint, ...]  # a mark after an early end (a lost grasp) is missing
    outcome: str  # how the episode ended ("time limit" when it held to the last mark)
    message: str

    @property
    def drift_deg(self) -> float | None:
        """How far the cap moved between the replay's end and the last point (negative: back);
        None when the episode ended before the replay did (no point at all)."""
        if not self.points:
            return None
        return self.points[-1].rotation_deg - self.points[0].rotation_deg

    def to_json(self) -> dict[str, object]:
        return {
            "cap": self.cap,
            "cap_diameter_mm": self.cap_diameter_mm,
            "replay_s": self.replay_s,
            "drift_deg": self.drift_deg,
            "outcome": self.outcome,
            "message": self.message,
            "points": [asdict(p) for p in self.points],
        }


def checked_marks(marks_s: Sequence[float]) -> list[float]:
    """`marks_s` sorted without repeats, each checked to lie in 0..`MAX_EXTRA_S` s, and 0 (the
    replay's own angle, where `HoldReport.drift_deg` starts) added where it is not there."""
    marks = {validate.number(m, "a hold mark", 0.0, MAX_EXTRA_S, unit="s") for m in marks_s}
    return sorted(marks | {0.0})


def hold_study(
    cap: int = 3,
    cap_diameter: float | None = None,
    marks_s: Sequence[float] = HOLD_MARKS_S,
) -> HoldReport:
    """Replay cap `cap`'s policy (as `replay_gist.py --cap N [--cap-diameter D]` does), then hold
    its last targets until the last of `marks_s` (seconds after the replay's end, each rounded
    to a whole tick) and report the cap at each mark; the episode ends early on a lost grasp."""
    marks = checked_marks(marks_s)
    agent = GistAgent.for_cap(cap, cap_diameter)
    tick_s = agent.timing.tick_s
    # a mark is reported at the tick it was rounded to (0.01 s is the replay's end at 0.02 s ticks)
    mark_ticks = {agent.ticks + int(round(m / tick_s)) for m in marks}
    env = cap_environment(
        cap, cap_diameter=cap_diameter, end_at_target=False, timing=agent.timing,
        time_limit_s=max(mark_ticks) * tick_s,
    )  # fmt: skip
    points: list[HoldPoint] = []
    timestep, tick = env.reset(), 0
    while not timestep.last():
        timestep = env.step(agent.step(timestep))
        tick += 1
        if tick in mark_ticks:
            obs = timestep.observation
            digits = tuple(f for f, on in zip(FINGERS, obs["touching"], strict=True) if on)
            points.append(
                HoldPoint(
                    round((tick - agent.ticks) * tick_s, 9),
                    float(obs["cap_angle_deg"][0]),
                    float(obs["cap_speed_deg_s"][0]),
                    digits,
                )
            )
    return HoldReport(
        cap, env.scene.cap.diameter_mm, agent.duration_s, tuple(points), env.outcome or "", env.message
    )
