"""Figures of `solve` a reader can check (issue 11 item 6): plan and side views to scale, PNG and SVG, linked from the
Markdown report, embedded in the self-contained HTML report, written all or nothing through the OutputSet."""

from __future__ import annotations

import base64
import contextlib
import copy
import hashlib
import io
import os
import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest

from reconstruct import cli
from reconstruct.inputs.scene import load_case
from reconstruct.inverse import solve
from reconstruct.output import figures
from reconstruct.output.outputs import OutputSet

CASES = Path(__file__).parent.parent / "cases"
ROOF = CASES / "roof-shooter-into-ground.toml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _run(args, capsys=None):
    o, e = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        code = cli.main(["solve", *map(str, args), "--samples", "1000", "--seed", "1"])
    return code, o.getvalue(), e.getvalue()


def _assert_png(data: bytes):
    assert data[:8] == PNG_MAGIC
    assert len(data) > 10_000   # a drawn figure, not an empty canvas


def _assert_svg(data: bytes):
    root = ET.fromstring(data)
    assert root.tag.endswith("svg"), root.tag
    assert len(list(root.iter())) > 50


@pytest.fixture(scope="module")
def tower():
    """A long flat shot: the detail panel and the side view's vertical exaggeration are both needed."""
    return solve(load_case(CASES / "long-shot-tower.toml"), 2000, seed=1)


@pytest.fixture(scope="module")
def tower_paths(tower):
    return figures._trace(tower, figures.candidate_indices(tower, 8, seed=1))


def _contains(ax, pts):
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
    pts = np.asarray(pts, float).reshape(-1, 2)
    return bool(np.all((pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)))


# ------------------------------------------------------------------------------------------------- the drawings
def test_plan_is_to_scale_and_shows_evidence_regions_and_straight_line(tower, tower_paths):
    fig = figures.plan_figure(tower, tower_paths)
    fig.canvas.draw()   # the layout and the equal aspect are applied at drawing time
    axes = fig.axes
    assert len(axes) == 2, "a 800 m shot with a few-metre region gets a detail panel"
    sh = tower.summary["shooter"]
    region = np.vstack([xy for xy, _ in figures.region_outlines(sh["region"])])
    evidence = [e.position[:2] for e in tower.case.evidence]
    for ax in axes:
        assert ax.get_aspect() == 1.0
        assert ax.get_xlabel() == "east (m)" and ax.get_ylabel() == "north (m)"
        # equal aspect in what is shown, not only in what was asked: a metre east is as long on the page as north
        bbox = ax.get_window_extent()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        assert bbox.width / (x1 - x0) == pytest.approx(bbox.height / (y1 - y0), rel=1e-3)
        assert _contains(ax, region)
        assert _contains(ax, sh["position_m"][:2])
    assert _contains(axes[0], evidence)
    assert _contains(axes[0], tower.summary["straight_line"]["position_m"][:2])
    # the detail panel is smaller than the whole scene and inside it
    assert np.ptp(axes[1].get_xlim()) < 0.5 * np.ptp(axes[0].get_xlim())
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    for want in ("95 % region", "50 % region", "straight-line answer", "admissible area", "evidence items",
                 "candidate paths"):
        assert any(want in t for t in labels), (want, labels)


def test_side_view_states_its_vertical_exaggeration(tower, tower_paths):
    fig = figures.side_figure(tower, tower_paths)
    fig.canvas.draw()
    ax = fig.axes[0]
    ve = fig.vertical_exaggeration
    assert ve > 1, "an 800 m shot with 40 m of height is exaggerated"
    assert ax.get_aspect() == pytest.approx(ve)
    assert f"vertical exaggeration ×{ve:g}" in ax.get_ylabel()
    bbox = ax.get_window_extent()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert (bbox.height / abs(y1 - y0)) / (bbox.width / abs(x1 - x0)) == pytest.approx(ve, rel=1e-3)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("ground" in t for t in labels) and any("admissible" in t for t in labels)
    # the muzzle end of the paths and the tower's estimate are in view
    sh = tower.summary["shooter"]
    p0, b = figures.line_of_fire(tower)
    a = float((np.asarray(sh["position_m"][:2]) - p0[:2]) @ b)
    assert _contains(ax, [a, sh["position_m"][2]])
    assert a == pytest.approx(sh["range_m"], rel=0.05)


def test_to_scale_side_view_says_so():
    assert figures.vertical_exaggeration(20.0, 14.0) == 1.0
    assert figures.vertical_exaggeration(800.0, 40.0) == 5.0   # 0.4 * 800 / 40 = 8 -> the round 5
    assert figures.nice_length(0.37) == 0.2 and figures.nice_length(730) == 500


def test_polygons_drawn_when_present_else_ellipses_labelled_summary(tower, tower_paths):
    from matplotlib.patches import Polygon

    res = copy.copy(tower)
    res.summary = copy.deepcopy(tower.summary)
    sh = res.summary["shooter"]
    c = np.asarray(sh["region"]["parts"][0]["polygon_m"]).mean(axis=0)
    square = (c + np.array([[-3, -2], [3, -2], [3, 2], [-3, 2]])).tolist()
    for key in ("region", "region_50"):
        for part in sh[key]["parts"]:
            part["polygon_m"] = square
    fig = figures.plan_figure(res, tower_paths)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "95 % region" in labels and "50 % region" in labels
    assert not any(t.startswith("95 % region,") for t in labels)
    drawn = [p.get_xy()[:4] for p in fig.axes[0].patches if isinstance(p, Polygon) and p.get_label() == "95 % region"]
    assert drawn and np.allclose(drawn[0], square)
    # a result whose regions are ellipses (the summary kind) is drawn and labelled as such
    res2 = copy.copy(tower)
    res2.summary = copy.deepcopy(tower.summary)
    sh2 = res2.summary["shooter"]
    sh2["region"]["parts"] = sh2["ellipses"]["95"]["parts"]
    sh2["region_50"]["parts"] = sh2["ellipses"]["50"]["parts"]
    fig = figures.plan_figure(res2, tower_paths)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "95 % region, ellipse (summary)" in labels


def test_two_branches_are_both_marked_with_their_share(tower, tower_paths):
    res = copy.copy(tower)
    res.summary = copy.deepcopy(tower.summary)
    sh = res.summary["shooter"]
    near = (np.asarray(sh["position_m"]) + [400.0, 0.0, 0.0]).tolist()
    sh["branches"] = [{**sh["branches"][0], "branch": 0, "mass": 0.7},
                      {**sh["branches"][0], "branch": 1, "mass": 0.3, "position_m": near}]
    sh["position_m"] = None   # a headline that gives two possibilities instead of one point
    for build in (figures.plan_figure, figures.side_figure):
        fig = build(res, tower_paths)
        fig.canvas.draw()
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert "solution branches (share of the posterior)" in labels
        assert "estimate (headline position)" not in labels
        notes = {t.get_text() for ax in fig.axes for t in ax.texts}
        assert {"branch 0 (70 %)", "branch 1 (30 %)"} <= notes
    assert _contains(figures.plan_figure(res, tower_paths).axes[0], np.array(near[:2]))


def test_the_same_solve_gives_the_same_svg(tower, tower_paths):
    a = figures._save(figures.plan_figure(tower, tower_paths), "svg")
    b = figures._save(figures.plan_figure(tower, tower_paths), "svg")
    assert a == b and b"<dc:date>" not in a


def test_candidates_are_weighted_draws(tower):
    w = tower.solutions["weight"]
    idx = figures.candidate_indices(tower, 50, seed=3)
    assert idx.size > 5 and np.all(w[idx] > 0) and np.unique(idx).size == idx.size
    zero = copy.copy(tower)
    zero.solutions = {**tower.solutions, "weight": np.zeros_like(w)}
    assert figures.candidate_indices(zero, 50).size == 0


# ------------------------------------------------------------------------------------------------- the command
@pytest.fixture(scope="module")
def user_case(tmp_path_factory):
    """The roof case with a description that tries to make the HTML report fetch something."""
    text = ROOF.read_text().replace(
        'description = ".45 ACP from a 12 m roof; direction from the entry ellipse in the ground"',
        'description = "<img src=\\"http://example.org/x.png\\"> and ![y](http://example.org/y.png) <script>x</script>"')
    assert "example.org" in text
    case = tmp_path_factory.mktemp("case") / "case.toml"
    case.write_text(text)
    return case


@pytest.fixture(scope="module")
def md_run(user_case, tmp_path_factory):
    """`solve CASE --report r.md`: the figures go to r_figures/ by default."""
    tmp = tmp_path_factory.mktemp("md")
    code, _, err = _run([user_case, "--report", tmp / "r.md"])
    assert code == 0, err
    return tmp


def test_report_links_figures_that_exist_and_are_valid(md_run):
    tmp_path = md_run
    folder = tmp_path / "r_figures"
    assert sorted(os.listdir(folder)) == sorted(figures.FIGURE_FILES)
    for name in figures.FIGURE_FILES:
        (_assert_png if name.endswith(".png") else _assert_svg)((folder / name).read_bytes())
    md = (tmp_path / "r.md").read_text()
    links = [x for x in re.findall(r"\]\(([^)\s]+)\)", md) if not x.startswith("http://example.org")]  # the user's
    assert {unquote(x) for x in links} == {f"r_figures/{n}" for n in figures.FIGURE_FILES}
    for x in links:
        assert not os.path.isabs(x) and (tmp_path / unquote(x)).is_file(), x
    assert "![Plan view](r_figures/plan.png)" in md and "![Side view](r_figures/side.png)" in md


def test_figures_folder_option_and_relative_links(tmp_path):
    (tmp_path / "rep").mkdir()
    code, _, err = _run([ROOF, "--report", tmp_path / "rep" / "r.md", "--figures", tmp_path / "my figs"])
    assert code == 0, err
    assert not (tmp_path / "rep" / "r_figures").exists()
    md = (tmp_path / "rep" / "r.md").read_text()
    links = re.findall(r"\]\(([^)\s]+)\)", md)
    assert links and all(x.startswith("../my%20figs/") for x in links), links
    for x in links:
        assert (tmp_path / "rep" / unquote(x)).resolve().is_file()
    # --figures alone: figures without a report
    code, _, err = _run([ROOF, "--figures", tmp_path / "only"])
    assert code == 0, err
    assert sorted(os.listdir(tmp_path / "only")) == sorted(figures.FIGURE_FILES)


def test_html_report_is_one_file_with_nothing_fetched(user_case, md_run, tmp_path):
    code, _, err = _run([user_case, "--report", tmp_path / "r.html", "--figures", tmp_path / "figs"])
    assert code == 0, err
    assert sorted(os.listdir(tmp_path)) == ["figs", "r.html"]
    html = (tmp_path / "r.html").read_text()
    assert html.startswith("<!DOCTYPE html>")
    srcs = re.findall(r"""src=["']([^"']*)""", html)
    assert len(srcs) == 2 and all(s.startswith("data:image/svg+xml;base64,") for s in srcs)
    for s in srcs:
        _assert_svg(base64.b64decode(s.split(",", 1)[1]))
    for bad in ("http://", "https://", "<script", "<link", "<iframe", "url("):
        assert bad not in html.replace("http://example.org", ""), bad   # the user's text is shown, escaped
    assert '<img src="http' not in html and "&lt;img src=" in html and "&lt;script&gt;" in html
    # the same content as the Markdown report of the same case: every section heading, every table row's first cell
    md = (md_run / "r.md").read_text()
    heads = re.findall(r"^## (.+)$", md, re.M)
    assert "Figures" in heads and "Result" in heads
    for h in heads:
        assert f"<h2>{h}</h2>" in html, h
    for cell in re.findall(r"^\| ([^|]+?) \|", md, re.M):
        if not set(cell) <= set("-"):
            assert f"<td>{cell}</td>" in html or f"<th>{cell}</th>" in html, cell


def test_a_contradiction_still_gets_its_figures(tmp_path):
    """No shooter (the region limits exclude every solution): the evidence, the admissible area and the straight
    line ignoring the limits are still drawn, and the layout needs no warning."""
    case = tmp_path / "contra.toml"
    case.write_text(ROOF.read_text().replace('north = ["-5 m", "10 m"]', 'north = ["100 m", "110 m"]'))
    assert 'north = ["100 m", "110 m"]' in case.read_text()
    code, _, err = _run([case, "--report", tmp_path / "c.md"])
    assert code == 3, err
    assert "Warning" not in err, err
    for name in figures.FIGURE_FILES:
        (_assert_png if name.endswith(".png") else _assert_svg)((tmp_path / "c_figures" / name).read_bytes())
    assert "![Plan view](c_figures/plan.png)" in (tmp_path / "c.md").read_text()


def test_figures_over_an_input_are_refused_and_nothing_written(tmp_path):
    case = tmp_path / "case.toml"
    shutil.copy(ROOF, case)
    before = _sha(case)
    figs = tmp_path / "figs"
    figs.mkdir()
    (figs / "plan.svg").symlink_to(case)   # writing plan.svg would replace the case file
    code, out, err = _run([case, "--figures", figs, "--report", tmp_path / "r.md"])
    assert code == 2
    assert "--figures (plan.svg)" in err and "never replaces an input" in err
    assert _sha(case) == before and (figs / "plan.svg").is_symlink()
    assert os.listdir(figs) == ["plan.svg"] and sorted(os.listdir(tmp_path)) == ["case.toml", "figs"]
    # a --figures that is a file (here the case itself) is refused too, and the case is untouched
    code, _, err = _run([case, "--figures", case])
    assert code == 2 and "a folder for the figures" in err
    assert _sha(case) == before and sorted(os.listdir(tmp_path)) == ["case.toml", "figs"]


def test_a_failing_figure_leaves_no_output(tmp_path, monkeypatch):
    def broken(*a, **k):
        raise RuntimeError("the side view failed")

    monkeypatch.setattr(figures, "side_figure", broken)
    code, _, err = _run([ROOF, "--report", tmp_path / "r.md", "--samples-out", tmp_path / "s.csv"])
    assert code == 70 and "the side view failed" in err
    assert os.listdir(tmp_path) == []


def test_a_failing_figure_write_leaves_no_folder_and_no_report(tmp_path, monkeypatch):
    real = OutputSet.write_with

    def write_with(self, flag, fn, **kw):
        if flag == "--figures (side.svg)":
            raise self._failed(self._get(flag), OSError(28, "No space left on device"))
        return real(self, flag, fn, **kw)

    monkeypatch.setattr(OutputSet, "write_with", write_with)
    code, _, err = _run([ROOF, "--report", tmp_path / "r.md"])
    assert code == 2 and "--figures (side.svg)" in err and "nothing was written" in err
    assert os.listdir(tmp_path) == []   # the figures folder it created is gone again
    # an existing folder stays, and stays empty
    (tmp_path / "figs").mkdir()
    code, _, err = _run([ROOF, "--report", tmp_path / "r.md", "--figures", tmp_path / "figs"])
    assert code == 2
    assert os.listdir(tmp_path) == ["figs"] and os.listdir(tmp_path / "figs") == []
