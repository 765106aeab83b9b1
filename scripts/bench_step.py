"""Raw mj_step throughput of each cap scene at its pre-grasp (single thread), beside the Menagerie hand.

Target: >= 10,000 steps/s for the project hand and not slower than the Menagerie hand.
"""

from __future__ import annotations

from gist_sim.cli import ArgumentParser, positive_int, run_cli
from gist_sim.paths import shared_dir
from gist_sim.scene import CAPS, load, step_rate

TARGET = 10_000.0


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--steps", type=positive_int, default=5000, help="mj_step calls per timing (default 5000)"
    )
    parser.add_argument(
        "--repeats", type=positive_int, default=3, help="timings per scene; the best counts (default 3)"
    )
    args = parser.parse_args(argv)
    shared = shared_dir()
    menagerie = shared / "menagerie_shadow_hand" / "right_hand.xml" if shared else None
    if menagerie is not None and not menagerie.is_file():
        menagerie = None
    print(f"{'cap':>4} {'diameter':>9} {'project hand':>14} {'Menagerie hand':>15}  verdict")
    ok = True
    for number, cap in CAPS.items():
        own = step_rate(load(cap=number), args.steps, args.repeats)
        other = (
            step_rate(load(cap=number, hand_xml=menagerie), args.steps, args.repeats) if menagerie else None
        )
        passed = own >= TARGET and (other is None or own >= other)
        ok &= passed
        other_text = f"{other:>11,.0f} /s" if other is not None else f"{'(absent)':>13}"
        verdict = "ok" if passed else "MISS"
        print(f"{number:>4} {cap.diameter_mm:>6.0f} mm {own:>11,.0f} /s {other_text}  {verdict}")
    print(f"target: >= {TARGET:,.0f} steps/s and not slower than the Menagerie hand")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(run_cli(main))
