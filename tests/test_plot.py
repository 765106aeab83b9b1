"""Fig. 5-style gist timelines are written as real, non-blank PNGs."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest

from gist_sim.errors import GistSimError
from gist_sim.gist import ActionGist, FingerGist, GistParams
from gist_sim.glove import FINGERS
from gist_sim.plot import MOTION_COLOURS, plot_gists


def gist(source: str, segments: list[tuple[int, int, int]]) -> ActionGist:
    fingers = {f: FingerGist.from_segments(segments) for f in FINGERS}
    return ActionGist(fingers, GistParams(), 62.5, source)


def colour_present(image: np.ndarray, hex_colour: str) -> bool:
    rgb = np.array([int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)]) / 255
    return bool(np.any(np.all(np.abs(image[..., :3] - rgb) < 0.02, axis=-1)))


def test_plot_writes_a_png_with_every_motion_colour_drawn(tmp_path) -> None:
    trials = [
        gist("a.txt", [(9, 0, 40), (7, 40, 120), (9, 120, 200)]),
        gist("b.txt", [(9, 0, 30), (2, 30, 150), (9, 150, 180)]),
    ]
    path = tmp_path / "gists.png"
    plot_gists(trials, path, titles=["trial a", "trial b"])
    image = mpimg.imread(path)
    assert image.shape[0] > 400 and image.shape[1] > 800
    assert image[..., :3].std() > 0.1  # not blank
    panels = image[: int(0.9 * image.shape[0])]  # above the legend, which shows every colour
    for motion in (2, 7, 9):
        assert colour_present(panels, MOTION_COLOURS[motion]), motion
    assert not colour_present(panels, MOTION_COLOURS[5])  # in neither gist


def test_plot_errors_leave_no_file(tmp_path) -> None:
    with pytest.raises(GistSimError, match="at least one"):
        plot_gists([], tmp_path / "x.png")
    with pytest.raises(GistSimError, match="titles"):
        plot_gists([gist("a", [(9, 0, 10)])], tmp_path / "x.png", titles=["a", "b"])
    with pytest.raises(GistSimError, match="cannot write"):
        plot_gists([gist("a", [(9, 0, 10)])], tmp_path / "missing" / "x.png")
    assert list(tmp_path.iterdir()) == []


def test_titles_are_drawn_literally_and_one_frame_segments_all_drawn(tmp_path) -> None:
    """A '$' in a file name is no mathtext; thousands of one-frame segments are all coloured."""
    alternating = [(m, k, k + 1) for k, m in enumerate([1, 8] * 2000)]
    path = tmp_path / "g.png"
    plot_gists([gist(r"$\frac{$.csv", alternating)], path)
    image = mpimg.imread(path)
    assert colour_present(image, MOTION_COLOURS[1]) and colour_present(image, MOTION_COLOURS[8])


def test_too_many_panels_are_refused_in_one_line(tmp_path) -> None:
    trial = gist("a.txt", [(9, 0, 40)])
    with pytest.raises(GistSimError, match=r"^21 gists in one picture: at most 20; plot them in groups$"):
        plot_gists([trial] * 21, tmp_path / "g.png")
    assert list(tmp_path.iterdir()) == []
