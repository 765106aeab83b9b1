"""The documentation cannot rot: every relative link in README.md and docs/*.md resolves (a
`#anchor` to a heading of its page, by GitHub's slug rules), and every shell block marked
runnable (a ```bash fence right after a `<!-- runnable -->` line) runs from the checkout's root
and exits 0, leaving the checkout as it was.

The blocks run in a mirror of the checkout (a temporary folder of symlinks to its top-level
entries, `out/` and `.git` left out), so what a command writes relative to the working directory
lands in the temporary folder; `python`, `python3` and `gist-sim` run this interpreter on this
checkout's package.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from gist_sim.paths import REPO_ROOT

PAGES = [REPO_ROOT / "README.md", *sorted((REPO_ROOT / "docs").glob("*.md"))]
RUNNABLE_MARKER = "<!-- runnable -->"
#: Entries of the checkout the mirror leaves out: git's own, and out/, where commands write.
NOT_MIRRORED = {".git", "out"}
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
INLINE_CODE = re.compile(r"(`+)(.+?)\1")
SCHEME = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")


@dataclass(frozen=True)
class CodeBlock:
    """A fenced block of a page: its info string, first line number (1-based) and text."""

    info: str
    line: int
    text: str
    runnable: bool


@dataclass(frozen=True)
class Page:
    """A Markdown page split into its prose lines (number, text) and its fenced code blocks."""

    path: Path
    prose: list[tuple[int, str]]
    blocks: list[CodeBlock]


def parse_page(path: Path) -> Page:
    """Split a page at its ``` fences; a block is runnable when the last non-blank line before
    its opening fence is the marker."""
    prose: list[tuple[int, str]] = []
    blocks: list[CodeBlock] = []
    opened: tuple[str, int, bool] | None = None  # (info, first line, runnable) of an open fence
    body: list[str] = []
    previous = ""  # the last non-blank line outside a block, or a block's closing fence
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        stripped = line.strip()
        if opened is None and stripped.startswith("```"):
            opened, body = (stripped.strip("`").strip(), number + 1, previous == RUNNABLE_MARKER), []
        elif opened is None:
            prose.append((number, line))
            previous = stripped or previous
        elif stripped.startswith("```") and not stripped.strip("`"):
            blocks.append(CodeBlock(opened[0], opened[1], "\n".join(body) + "\n", opened[2]))
            opened, previous = None, stripped
        else:
            body.append(line)
    assert opened is None, f"{path}: the fence opened on line {opened[1] - 1} is never closed"
    return Page(path, prose, blocks)


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: its text (links and code reduced to their text),
    lower-cased, every character but letters, digits, `_`, `-` and spaces dropped, spaces -> `-`."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    text = re.sub(r"<[^>]+>", "", text).replace("`", "")
    text = re.sub(r"(\*\*|__|\*)", "", text)
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def anchors(page: Page) -> set[str]:
    """Every heading's anchor; a repeated slug gets -1, -2, ... as on GitHub."""
    seen: dict[str, int] = {}
    found = set()
    for _, line in page.prose:
        match = re.match(r"^ {0,3}#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not match:
            continue
        slug = github_slug(match.group(1))
        count = seen.get(slug, 0)
        seen[slug] = count + 1
        found.add(slug if count == 0 else f"{slug}-{count}")
    return found


def shown(path: Path) -> str:
    """A page's path as the messages give it: relative to the checkout when inside it."""
    return str(path.relative_to(REPO_ROOT)) if path.is_relative_to(REPO_ROOT) else path.name


def broken_links(page: Page) -> list[str]:
    """`page:line: target (why)` for every relative link or image that does not resolve."""
    broken = []
    for number, line in page.prose:
        for target in LINK.findall(INLINE_CODE.sub("code", line)):
            if SCHEME.match(target):
                continue
            file, _, anchor = target.partition("#")
            path = (page.path.parent / file).resolve() if file else page.path
            where = f"{shown(page.path)}:{number}: {target}"
            if not path.exists():
                broken.append(f"{where} (no such file)")
            elif anchor and path.suffix == ".md" and anchor not in anchors(parse_page(path)):
                broken.append(f"{where} (no heading with anchor #{anchor})")
    return broken


def runnable_blocks(page: Page) -> list[CodeBlock]:
    """The page's blocks marked runnable, in order."""
    return [block for block in page.blocks if block.runnable]


def mirror_checkout(folder: Path) -> Path:
    """A folder of symlinks to the checkout's top-level entries (not .git, not out/)."""
    root = folder / "checkout"
    root.mkdir()
    for entry in REPO_ROOT.iterdir():
        if entry.name not in NOT_MIRRORED:
            (root / entry.name).symlink_to(entry)
    return root


def interpreter_commands(folder: Path) -> Path:
    """A bin folder whose `python`, `python3` and `gist-sim` run this interpreter."""
    bin_dir = folder / "bin"
    bin_dir.mkdir()
    commands = {"python": "", "python3": "", "gist-sim": " -m gist_sim.cli"}
    for name, module in commands.items():
        wrapper = bin_dir / name
        wrapper.write_text(f'#!/bin/sh\nexec "{sys.executable}"{module} "$@"\n')
        wrapper.chmod(0o755)
    return bin_dir


def checkout_state() -> str | None:
    """git's view of the checkout, ignored files included; None where git or the repository is
    absent."""
    if shutil.which("git") is None:
        return None
    done = subprocess.run(
        ["git", "status", "--porcelain", "--ignored", "--untracked-files=all"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
    )
    return done.stdout if done.returncode == 0 else None


def run_blocks(blocks: list[CodeBlock], page: Path, folder: Path) -> list[str]:
    """Run the blocks in order in one mirror of the checkout; `page:line: ...` per failure."""
    root = mirror_checkout(folder)
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT), PYTHONDONTWRITEBYTECODE="1")
    env["PATH"] = f"{interpreter_commands(folder)}{os.pathsep}{env.get('PATH', '')}"
    failures = []
    for block in blocks:
        if block.info != "bash":
            failures.append(f"{shown(page)}:{block.line}: marked runnable, but not a ```bash block")
            continue
        done = subprocess.run(
            ["bash", "-e", "-u", "-o", "pipefail", "-c", block.text],
            cwd=root,
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        if done.returncode != 0:
            tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-8:])
            failures.append(f"{shown(page)}:{block.line}: exit status {done.returncode}\n{tail}")
    written = sorted(p.name for p in root.iterdir() if p.name not in NOT_MIRRORED and not p.is_symlink())
    written = [name for name in written if name != "MUJOCO_LOG.TXT"]  # MuJoCo's log; git ignores it
    if written:
        failures.append(f"{shown(page)}: its commands write into the checkout's root: {', '.join(written)}")
    return failures


@pytest.mark.parametrize("path", PAGES, ids=shown)
def test_every_relative_link_resolves(path: Path) -> None:
    broken = broken_links(parse_page(path))
    assert not broken, "broken links:\n" + "\n".join(broken)


PAGES_WITH_COMMANDS = [path for path in PAGES if runnable_blocks(parse_page(path))]


@pytest.mark.parametrize("path", PAGES_WITH_COMMANDS, ids=shown)
def test_runnable_commands_exit_0_and_leave_the_checkout_clean(path: Path, tmp_path: Path) -> None:
    before = checkout_state()
    failures = run_blocks(runnable_blocks(parse_page(path)), path, tmp_path)
    assert not failures, "\n".join(failures)
    assert checkout_state() == before, "the commands changed the checkout (git status)"


def test_readme_and_a_docs_page_have_runnable_commands() -> None:
    """The marker is in use where the tour and the command line are documented."""
    names = {shown(path) for path in PAGES_WITH_COMMANDS}
    assert {"README.md", "docs/cli.md"} <= names


def test_readme_test_command_is_the_ci_command() -> None:
    """CI (.ci/run) runs the README's test command, with the same install options."""
    blocks = parse_page(REPO_ROOT / "README.md").blocks
    command = next(b.text.strip() for b in blocks if "pytest" in b.text)
    install, _, tests = command.partition(" && ")
    ci = (REPO_ROOT / ".ci" / "run").read_text().splitlines()
    assert tests in [line.strip() for line in ci]
    assert any(line.strip().endswith(install.removeprefix("pip install ")) for line in ci if "pip" in line)


def test_github_slugs() -> None:
    """Hand-computed from GitHub's rules: punctuation and code marks dropped, spaces -> hyphens."""
    assert github_slug("Presets: paper and robust") == "presets-paper-and-robust"
    assert (
        github_slug("Certification: does the demonstrated gist turn the cap? (`gist_sim.certify`)")
        == "certification-does-the-demonstrated-gist-turn-the-cap-gist_simcertify"
    )
    assert github_slug("`gist-sim render`: a picture") == "gist-sim-render-a-picture"
    assert github_slug("Fig. 5 reproduced") == "fig-5-reproduced"
    assert github_slug("Real recordings (`../shared`, optional)") == "real-recordings-shared-optional"


def test_the_checks_catch_rot(tmp_path: Path) -> None:
    """A missing file, a wrong anchor, a failing marked command, a marked block that is not bash
    and a file written into the checkout's root are all reported; a repeated heading's anchor
    gets its -1; an unmarked block and links in code are left alone."""
    page = tmp_path / "page.md"
    page.write_text(
        "# Title\n\n## Part\n\n## Part\n\n"
        "[ok](#part-1) [gone](missing.md) [bad anchor](#nope) `[not a link](missing.md)`\n\n"
        "```bash\nfalse\n```\n\n<!-- runnable -->\n```bash\necho fine\nfalse\n```\n"
        "\n<!-- runnable -->\n```python\nprint()\n```\n"
        "\n<!-- runnable -->\n```bash\ntouch stray.txt\n```\n"
    )
    parsed = parse_page(page)
    assert anchors(parsed) == {"title", "part", "part-1"}
    broken = [line.split(": ", 1)[1] for line in broken_links(parsed)]
    assert broken == ["missing.md (no such file)", "#nope (no heading with anchor #nope)"]
    blocks = runnable_blocks(parsed)
    assert [b.line for b in blocks] == [15, 21, 26]
    failures = run_blocks(blocks, page, tmp_path)
    assert [f.split("\n")[0] for f in failures] == [
        "page.md:15: exit status 1",
        "page.md:21: marked runnable, but not a ```bash block",
        "page.md: its commands write into the checkout's root: stray.txt",
    ]
