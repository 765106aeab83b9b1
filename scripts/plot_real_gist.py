"""Draw the Fig. 5-style gist of a real recording from ../shared (the picture in docs/gist.md).

    python scripts/plot_real_gist.py [--recording glove-real/...txt] [--format dbks]
                                     [--sigma 5 10] [-o OUT.png | --update-committed]

The recording is read from the shared folder (never part of the project); one panel per sigma.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path

from gist_sim.cli import ArgumentParser, add_update_committed, refuse_outputs_with_update_committed, run_cli
from gist_sim.errors import GistSimError
from gist_sim.files import check_outputs, regenerated_path
from gist_sim.gist import extract
from gist_sim.gist.paper import check_sigma
from gist_sim.glove import FORMATS, load
from gist_sim.glove.dbks import annotation_path, read_dbks_annotation
from gist_sim.paths import REPO_ROOT, shared_dir
from gist_sim.plot import plot_gists

DEFAULT = "glove-real/dbks_hbrs_grasp2014/r_01_11_ex03-rad-004-grasp-su04.txt"


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recording", default=DEFAULT, help="path inside ../shared (default: %(default)s)")
    parser.add_argument("--format", choices=FORMATS, help="glove format (default: told from the content)")
    parser.add_argument("--sigma", type=float, nargs="+", default=[5.0, 10.0],
                        help="one panel per sigma of the paper's extractor (default: 5 10)")  # fmt: skip
    parser.add_argument("-o", "--output", type=Path, help="PNG to write (default: out/docs/gist_dbks.png)")
    add_update_committed(parser, "docs/gist_dbks.png")
    args = parser.parse_args(argv)
    refuse_outputs_with_update_committed(parser, args, "--output")

    def run() -> int:
        sigmas = [check_sigma(sigma, "--sigma") for sigma in args.sigma]
        committed = REPO_ROOT / "docs" / "gist_dbks.png"
        args.output = args.output or regenerated_path(committed, args.update_committed)
        shared = shared_dir()
        source = None if shared is None else shared / args.recording
        annotated = None if source is None else annotation_path(source)
        check_outputs(  # first, with or without ../shared
            {"output": (args.output, ".png")},
            [source, annotated],
            committed=("output",) if args.update_committed else (),
        )
        if source is None:
            given = os.environ.get("GIST_SIM_SHARED")
            where = f"GIST_SIM_SHARED={given} is no folder" if given else "../shared is absent"
            raise GistSimError(f"{where}; this script draws a recording from it")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            recording = load(source, format=args.format)
        has_annotation = annotated is not None and annotated.exists()
        annotation = read_dbks_annotation(annotated, recording.n_frames) if has_annotation else []
        phases = [(name.lstrip("."), start) for name, start, _ in annotation]
        gists = [extract(recording, sigma=sigma) for sigma in sigmas]
        titles = [f"{source.name}, sigma {s:g}" for s in args.sigma]
        plot_gists(gists, args.output, titles=titles, phases=phases)
        print(f"wrote {args.output}")
        return 0

    return run_cli(run)


if __name__ == "__main__":
    sys.exit(main())
