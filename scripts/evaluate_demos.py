"""Full evaluation of the demonstrations: table, JSON, sweep plots and the Fig. 5 picture.

Scores every method on the shipped demonstrations with the sensor-model sweeps and the
rest-flicker levels (`evaluate.FLICKER_LEVELS`; level 2.6 re-senses data/demos_flicker byte
for byte), and on the twist variants (data/demos_variants) at the same levels: eval_results.*
and eval_variants.* (a few minutes on one core); `gist-sim evaluate DIR` is the quick version.
"""

from __future__ import annotations

from pathlib import Path

from gist_sim import evaluate
from gist_sim.cli import ArgumentParser, add_update_committed, refuse_outputs_with_update_committed, run_cli
from gist_sim.demo import DEMO_SETS, DEMOS_DIR
from gist_sim.files import check_outputs, folder_files, regenerated_path, write_text
from gist_sim.paths import REPO_ROOT, shared_dir


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__)
    parser.add_argument("--demos", default=str(DEMOS_DIR),
                        help=f"demonstrations (default: {DEMOS_DIR.relative_to(REPO_ROOT)})")  # fmt: skip
    variants = DEMO_SETS["demos_variants"].folder
    parser.add_argument(
        "--variants",
        default=str(variants),
        help=f"twist variants (default: {variants.relative_to(REPO_ROOT)}), scored into "
        "eval_variants.* in --out",
    )
    parser.add_argument("--out", help="folder for the PNGs and eval_variants.* (default: out/docs)")
    parser.add_argument("--json", help="JSON output (default: out/docs/eval_results.json)")
    parser.add_argument("--markdown", help="table output (default: out/docs/eval_results.md)")
    add_update_committed(parser, "docs/ figures and tables")
    args = parser.parse_args(argv)
    refuse_outputs_with_update_committed(parser, args, "--out", "--json", "--markdown")

    def run() -> int:
        if not (args.out and args.json and args.markdown):  # else out/docs is not made
            docs = regenerated_path(REPO_ROOT / "docs", args.update_committed)
            args.out = args.out or str(docs)
            args.json = args.json or str(docs / "eval_results.json")
            args.markdown = args.markdown or str(docs / "eval_results.md")
        variants_json, variants_markdown = (
            str(Path(args.out) / f"eval_variants.{s}") for s in ("json", "md")
        )
        for folder in (args.demos, args.variants):  # both read, before the minutes of work on the first
            evaluate.load_demos(folder)
        outputs = {
            "--out": (args.out, "/"),
            "--json": (args.json, ".json"),
            "--markdown": (args.markdown, ".md"),
            "--out (eval_variants.json)": (variants_json, ".json"),
            "--out (eval_variants.md)": (variants_markdown, ".md"),
        }
        check_outputs(
            outputs,
            folder_files(args.demos) + folder_files(args.variants),
            committed=list(outputs) if args.update_committed else (),
        )
        levels = evaluate.FLICKER_LEVELS
        result = evaluate.evaluate(
            args.demos, shared=shared_dir(), sweeps=True, progress=True, flicker_levels=levels
        )
        evaluate.save_json(result, args.json)
        write_text(args.markdown, result.markdown())
        variants = evaluate.evaluate(args.variants, flicker_levels=levels)
        evaluate.save_json(variants, variants_json)
        write_text(variants_markdown, variants.markdown())
        for path in evaluate.plot_sweeps(result, args.out):
            print(f"wrote {path}")
        figure = evaluate.plot_fig5(evaluate.load_demos(args.demos), Path(args.out) / "demos_fig5.png")
        print(f"wrote {figure}")
        print(result.markdown())
        print(variants.markdown())
        return 0

    return run_cli(run)


if __name__ == "__main__":
    raise SystemExit(main())
