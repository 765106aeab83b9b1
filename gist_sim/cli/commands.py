"""The subcommands of `gist-sim` (render, view, extract, consensus, plot, evaluate): each parses
its arguments and calls the package; `command` registers one in `COMMANDS`, `build_parser` makes
the parser of them all, `main` runs one."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from gist_sim.cli.arguments import ArgumentParser
from gist_sim.cli.running import run_cli
from gist_sim.errors import GistSimError
from gist_sim.files import (
    check_output,
    check_outputs,
    folder_files,
    same_file,
)

if TYPE_CHECKING:
    from gist_sim.gist import ActionGist

#: name -> (help, function that adds the arguments, function that runs the command)
Command = tuple[str, Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], int]]
COMMANDS: dict[str, Command] = {}


def command(name: str, help: str, arguments: Callable[[argparse.ArgumentParser], None]):
    """Register a subcommand: `@command("extract", "...", add_extract_arguments)`."""

    def register(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
        COMMANDS[name] = (help, arguments, run)
        return run

    return register


def _add_render_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--cap", type=int, default=3, choices=(1, 2, 3, 4), help="table cap 1-4 (default 3: 55 mm)"
    )
    p.add_argument("--cap-diameter", type=float, metavar="MM", help="any cap size, 25-80 mm (not --cap)")
    p.add_argument("--hand-xml", metavar="PATH", help="another Shadow hand MJCF (e.g. Menagerie)")
    p.add_argument("-o", "--output", required=True, metavar="PNG", help="image to write (.png)")
    p.add_argument("--width", type=int, default=640, help="pixels (default 640)")
    p.add_argument("--height", type=int, default=480, help="pixels (default 480)")
    p.add_argument("--camera", metavar="NAME", help="camera name (default: the scene's closeup)")


@command("render", "Render a cap scene at its pre-grasp to a PNG.", _add_render_arguments)
def _run_render(args: argparse.Namespace) -> int:
    from gist_sim import render

    output = check_output(args.output, ".png", *filter(None, [args.hand_xml]))
    backend = render.gl_backend()  # before mujoco is imported, so that OSMesa can stand in
    from gist_sim import scene

    loaded = scene.load(cap=args.cap, hand_xml=args.hand_xml, cap_diameter=args.cap_diameter)
    loaded.reset()
    camera = args.camera or scene.CAMERA
    with render.OffscreenRenderer(loaded.model, args.width, args.height, camera) as renderer:
        render.save_png(renderer.render(loaded.data), output)
    print(
        f"wrote {output} ({args.width}x{args.height}, {loaded.cap.diameter_mm:g} mm cap, "
        f"camera {camera}, {render.BACKEND_NAMES[backend]})"
    )
    return 0


def _add_view_arguments(p: argparse.ArgumentParser) -> None:
    from gist_sim.replay import BASELINES

    p.add_argument("--cap", type=int, default=3, choices=(1, 2, 3, 4), help="table cap (default 3: 55 mm)")
    p.add_argument("--cap-diameter", type=float, metavar="MM", help="any cap size, 25-80 mm (the size law)")
    p.add_argument(
        "--baseline", choices=BASELINES, help="replay the glove's joint angles instead of the gist"
    )
    p.add_argument(
        "--slowmo",
        type=float,
        metavar="X",
        help="times slower than simulated (default: a twist lasts >= 5 s)",
    )
    p.add_argument("--once", action="store_true", help="play once and return (default: loop until closed)")


@command(
    "view",
    "Play a cap's replay in MuJoCo's interactive viewer (needs a display; else see --video).",
    _add_view_arguments,
)
def _run_view(args: argparse.Namespace) -> int:
    from gist_sim import validate, viewer
    from gist_sim.replay import replay
    from gist_sim.replay_video import SLOWMO_RANGE, default_slowmo
    from gist_sim.scene import cap_spec

    cap_spec(args.cap, args.cap_diameter)  # the arguments first, then the display, then the work
    if args.slowmo is not None:
        validate.number(args.slowmo, "--slowmo", *SLOWMO_RANGE)
    given = {"--cap-diameter": args.cap_diameter, "--baseline": args.baseline, "--slowmo": args.slowmo}
    viewer.require_display(args.cap, options=[f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
                                              for k, v in given.items() if v is not None])  # fmt: skip

    result = replay(
        cap=args.cap,
        cap_diameter=args.cap_diameter,
        baseline=args.baseline,
        slowmo=args.slowmo,
        controls=False,
    )
    print(result.report())
    slowmo = args.slowmo or default_slowmo(result)
    rotation = result.rotation
    shown = viewer.play(result.scene, rotation.qpos, rotation.time_s, slowmo=slowmo, loop=not args.once)
    print(f"showed {shown} frames of {rotation.sim_time_s:.2f} s simulated, slow motion {slowmo:g}x")
    return 0


# --- extract / consensus / plot: glove recordings to action gists --------------------------


def _noise_floor(text: str) -> str | float:
    """--noise-floor: "auto" or a number."""
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is neither 'auto' nor a number") from None


def _add_extract_arguments(p: argparse.ArgumentParser) -> None:
    from gist_sim.gist import PRESETS
    from gist_sim.glove import FORMATS, UNITS

    p.add_argument("file", type=Path, metavar="FILE", help="glove recording")
    p.add_argument("--format", choices=FORMATS, help="file format (default: from the content)")
    p.add_argument("--units", choices=UNITS, help="units of a csv, npz or mat (default: guessed)")
    p.add_argument("--map", type=Path, metavar="JSON", help="per-finger channel map (docs/glove.md)")
    p.add_argument("--rate", type=float, metavar="HZ", help="frame rate of files without time")
    p.add_argument("--preset", choices=tuple(PRESETS), default="paper", help="extractor (default: paper)")
    p.add_argument("--sigma", type=float, help="Gaussian width, frames (default 5)")
    p.add_argument("--eps", type=float, help="Eq. 1 epsilon (default 0.05)")
    p.add_argument(
        "--deadband", type=float, metavar="UNITS",
        help="paper: idle if every frame difference |v| <= this, in the recording's units (default 0)",
    )  # fmt: skip
    p.add_argument("--threshold", type=float, help="paper: idle fraction (default 0.9)")
    p.add_argument("--window", type=int, help="paper: idle window, frames (default 20)")
    p.add_argument(
        "--noise-floor",
        type=_noise_floor,
        metavar="auto|H",
        help="robust: per-channel noise floor, auto or H in the recording's units (default auto)",
    )
    p.add_argument("--switch-penalty", type=float, metavar="FRAMES", help="robust: Potts penalty (default 2)")
    p.add_argument("-o", "--output", type=Path, metavar="JSON", help="gist to write (else print)")


@command("extract", "Extract the per-finger action gist of a glove recording.", _add_extract_arguments)
def _run_extract(args: argparse.Namespace) -> int:
    from gist_sim import glove
    from gist_sim.demo import truth_path
    from gist_sim.gist import PRESETS, extract, preset_params

    # the recording's truth sidecar too: a gist written over it would lose the annotation
    check_outputs({"output": (args.output, ".json")}, [args.file, truth_path(Path(args.file)), args.map])
    names = ("sigma", "eps", "deadband", "threshold", "window", "noise_floor", "switch_penalty")
    overrides = {name: getattr(args, name) for name in names if getattr(args, name) is not None}
    fields = PRESETS[args.preset][0]._fields
    for name in overrides:  # by its flag, not its Python field (and not the fields with no flag)
        if name not in fields:
            owner = next(preset for preset, (kind, _) in PRESETS.items() if name in kind._fields)
            takes = ", ".join(f"--{n.replace('_', '-')}" for n in names if n in fields)
            raise GistSimError(
                f"--{name.replace('_', '-')} is a {owner}-preset option: add --preset {owner}, or leave it "
                f"out (the {args.preset} preset takes {takes})"
            )
    try:
        preset_params(args.preset, **overrides)  # before the file: a bad parameter is the only line
    except ValueError as error:
        raise GistSimError(f"{error}; see gist-sim extract --help") from None
    recording = glove.load(
        args.file, format=args.format, units=args.units, channel_map=args.map, rate_hz=args.rate
    )
    gist = extract(recording, args.preset, **overrides)
    print(
        f"{args.file}: {recording.format}, {recording.n_frames} frames at "
        f"{recording.rate_hz:.4g} Hz ({recording.duration_s:.1f} s, {recording.units}), "
        f"sigma {gist.params.sigma:g}, preset {gist.preset}"
    )
    _print_summary(gist)
    if args.output is not None:
        gist.save(args.output)
        print(f"wrote {args.output}")
    return 0


def _add_consensus_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("gists", type=Path, nargs="+", metavar="GIST", help="gist JSON files")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="JSON", help="the consensus to write")


@command(
    "consensus",
    "Combine the gists of several trials of one task into the popular gist.",
    _add_consensus_arguments,
)
def _run_consensus(args: argparse.Namespace) -> int:
    from gist_sim.gist import ActionGist, ConsensusInfo, consensus

    check_outputs({"output": (args.output, ".json")}, args.gists)
    for i, path in enumerate(args.gists):  # the same trial twice would count its vote twice
        twin = next((other for other in args.gists[:i] if same_file(path, other)), None)
        if twin is not None:
            raise GistSimError(f"{path} is {twin} again: give each trial's gist once")
    gists = [ActionGist.load(path) for path in args.gists]
    for path, gist in zip(args.gists, gists, strict=True):  # its trials would vote again through it
        if gist.consensus is not None:
            trials = len(gist.consensus.trials)
            raise GistSimError(f"{path} is itself a consensus of {trials} trials: give the trials' own gists")
    try:
        popular = consensus(gists)
    except ValueError as error:
        raise GistSimError(f"cannot combine these gists: {error}") from None
    assert popular.consensus is not None
    how = "" if popular.consensus.method == ConsensusInfo.method else f" ({popular.consensus.method})"
    print(f"consensus of {len(gists)} gist{'s' * (len(gists) != 1)}{how}")
    _print_summary(popular)
    _print_agreement(popular)
    popular.save(args.output)
    print(f"wrote {args.output}")
    return 0


def _add_plot_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("gists", type=Path, nargs="+", metavar="GIST", help="gist JSON files")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="PNG", help="the picture to write")
    p.add_argument("--title", action="append", help="a title per gist, repeated (default: the recordings)")


@command("plot", "Draw gists as a Fig. 5-style timeline (one row per finger).", _add_plot_arguments)
def _run_plot(args: argparse.Namespace) -> int:
    from gist_sim.gist import ActionGist
    from gist_sim.plot import plot_gists

    check_outputs({"output": (args.output, ".png")}, args.gists)
    if args.title is not None and len(args.title) != len(args.gists):
        gists = f"{len(args.gists)} gist{'s' * (len(args.gists) != 1)}"
        raise GistSimError(f"{len(args.title)} --title for {gists}; give one each")
    gists = [ActionGist.load(path) for path in args.gists]
    plot_gists(gists, args.output, titles=args.title)
    print(f"wrote {args.output}")
    return 0


# --- evaluate: the extractor and baselines against the demonstrator's ground truth ---------


def _add_evaluate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("directory", type=Path, metavar="DIR", help="demonstrations (csv + .truth.json)")
    from gist_sim.gist import PRESETS

    p.add_argument("--json", type=Path, metavar="OUT", help="write every figure as JSON")
    p.add_argument(
        "--preset", choices=tuple(PRESETS), help="score only this preset's extractor (default: both)"
    )
    p.add_argument(
        "--plots",
        type=Path,
        metavar="DIR",
        help="also sweep the sensor model and sigma (minutes) and write PNGs here",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")


@command(
    "evaluate",
    "Score the GMRF extractor and baselines against demonstrations with ground truth.",
    _add_evaluate_arguments,
)
def _run_evaluate(args: argparse.Namespace) -> int:
    from gist_sim import evaluate
    from gist_sim.paths import shared_dir

    read = folder_files(args.directory) or [args.directory]
    check_outputs({"--json": (args.json, ".json"), "--plots": (args.plots, "/")}, read)
    if args.plots is not None:  # the sweeps re-sense every trial: refuse before the minutes of scoring
        other = next((d for d in evaluate.load_demos(args.directory) if not evaluate.resensable(d)), None)
        if other is not None:
            raise GistSimError(
                f"--plots re-senses the demonstrations, and {other.recording.source}'s truth names no "
                "demonstrator cap, trial and seed to do it with: leave out --plots"
            )
    result = evaluate.evaluate(
        args.directory,
        shared=shared_dir(),
        sweeps=args.plots is not None,
        progress=not args.quiet,
        preset=args.preset,
    )
    print(result.markdown(), end="")
    if args.json is not None:
        evaluate.save_json(result, args.json)
        print(f"wrote {args.json}")
    if args.plots is not None:
        for path in evaluate.plot_sweeps(result, args.plots):
            print(f"wrote {path}")
    return 0


#: Motions shown per finger in the summary before it is cut short.
SUMMARY_MOTIONS = 24


def _print_summary(gist: ActionGist) -> None:
    """One line per finger: segment count, then the meta-motion sequence."""
    print("finger  segments  motions")
    for name, finger in gist.fingers.items():
        motions = [str(m) for m in finger.motions]
        shown = " ".join(motions[:SUMMARY_MOTIONS])
        more = f" ... (+{len(motions) - SUMMARY_MOTIONS})" if len(motions) > SUMMARY_MOTIONS else ""
        print(f"{name:<7} {len(motions):>8}  {shown}{more}")


def _print_agreement(popular: ActionGist) -> None:
    """Per finger: the share of trials whose motion sequence is the consensus, and each
    trial's edit distance to it (trials named by file, in the order given)."""
    info = popular.consensus
    if info is None:
        return
    names = [Path(trial).name for trial in info.trials]
    print("finger  agreement  edit distance per trial (" + ", ".join(names) + ")")
    for name, finger in info.fingers.items():
        distances = " ".join(str(d) for d in finger.distances)
        print(f"{name:<7} {finger.agreement:>9.0%}  {distances}")


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(
        prog="gist-sim",
        description="Data-glove action gists transferred to a simulated Shadow hand.",
    )
    from gist_sim import __version__

    parser.add_argument("--version", action="version", version=f"gist-sim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (help_text, arguments, run) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        arguments(p)
        p.set_defaults(run=run, parser=p)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """`gist-sim COMMAND ...`: parse, then run the command under `run_cli`. Arguments left over
    are the command's to refuse, so that the message points at its own --help."""
    parser = build_parser()
    words = sys.argv[1:] if argv is None else list(argv)
    first = str(words[0]) if words else ""
    if first.startswith("-") and first.split("=")[0] not in parser._option_string_actions:
        parser.error(f"unrecognized arguments: {first}")  # it said "COMMAND required"
    args, extra = parser.parse_known_args(words)
    if extra:
        args.parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return run_cli(lambda: args.run(args))
