"""Full evaluation of the shipped demonstrations: table, JSON, sweep plots and the Fig. 5 picture.

Runs the sensor-model sweeps (a few minutes on one core); `gist-sim evaluate DIR` is the quick
version without them.
"""

from __future__ import annotations

from pathlib import Path

from gist_sim import evaluate
from gist_sim.cli import ArgumentParser, add_update_committed, run_cli
from gist_sim.demo import DEMOS_DIR
from gist_sim.files import check_outputs, folder_files, write_text
from gist_sim.paths import REPO_ROOT, regenerated_path, shared_dir


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__)
    parser.add_argument("--demos", default=str(DEMOS_DIR), help="demonstrations (default: %(default)s)")
    parser.add_argument("--out", help="folder for the PNGs (default: out/docs)")
    parser.add_argument("--json", help="JSON output (default: out/docs/eval_results.json)")
    parser.add_argument("--markdown", help="table output (default: out/docs/eval_results.md)")
    add_update_committed(parser, "docs/ figures and tables")
    args = parser.parse_args(argv)

    def run() -> int:
        docs = regenerated_path(REPO_ROOT / "docs", args.update_committed)
        args.out = args.out or str(docs)
        args.json = args.json or str(docs / "eval_results.json")
        args.markdown = args.markdown or str(docs / "eval_results.md")
        check_outputs(
            {"--out": (args.out, "/"), "--json": (args.json, ".json"), "--markdown": (args.markdown, ".md")},
            folder_files(args.demos),
        )
        result = evaluate.evaluate(args.demos, shared=shared_dir(), sweeps=True, progress=True)
        evaluate.save_json(result, args.json)
        write_text(args.markdown, result.markdown())
        for path in evaluate.plot_sweeps(result, args.out):
            print(f"wrote {path}")
        figure = evaluate.plot_fig5(evaluate.load_demos(args.demos), Path(args.out) / "demos_fig5.png")
        print(f"wrote {figure}")
        print(result.markdown())
        return 0

    return run_cli(run)


if __name__ == "__main__":
    raise SystemExit(main())
