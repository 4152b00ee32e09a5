"""`report.html`: what it holds for a plan and a simulation, and how a real headless browser
shows it (a screenshot with the table and every image in it)."""

import html.parser
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from hexjax.errors import InputError
from hexjax.files.json_file import write_json
from hexjax.jobs import report_page
from tests.animation_runs import PLAN_SUMMARY, SIMULATE_SUMMARY, write_plan_run, write_simulate_run

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
HEADER_RGB = (0xDB, 0xE4, 0xF0)  # the table heading's background (report_html.STYLE)


class _Page(html.parser.HTMLParser):
    """The cells' texts, the media's sources and the links of a page."""

    def __init__(self, text: str):
        super().__init__()
        self.cells, self.sources, self.links, self._cell = [], [], [], None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        if tag in ("td", "th"):
            self._cell = ""
        if tag in ("img", "video"):
            self.sources.append(dict(attrs)["src"])
        if tag == "a":
            self.links.append(dict(attrs)["href"])

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.cells.append(self._cell)
            self._cell = None


def _solid_png(path, size, rgb):
    Image.new("RGB", size, rgb).save(path)


def test_plan_report_holds_the_pick_and_the_figures_there(tmp_path):
    run = write_plan_run(tmp_path / "plan")
    _solid_png(run / "pareto_front.png", (8, 8), (255, 0, 255))
    _solid_png(run / "joint_space.png", (8, 8), (0, 255, 255))
    page = _Page(report_page.write(run).read_text())
    objectives = PLAN_SUMMARY["pick"]["objectives"]
    pairs = dict(zip(page.cells[::2], page.cells[1::2], strict=True))
    assert float(pairs["motion time [s]"]) == pytest.approx(objectives["time_s"])
    assert float(pairs["path length [mm]"]) == pytest.approx(objectives["path_length"] * 1e3)
    assert pairs["least margin: reach"] == "+0.250"
    assert pairs["Pareto front"] == "8 members, 7 feasible"
    assert page.sources == ["pareto_front.png", "joint_space.png"], "the figures that exist"
    assert "No animation yet" in (run / "report.html").read_text()


def test_plan_report_says_which_knot_intervals_sit_on_their_lower_bound(tmp_path):
    run = write_plan_run(tmp_path / "plan")
    lower = {"lower": ["dt2_s", "dt5_s"], "upper": []}
    bounds = {
        "interval_s": [0.01, 1.0],
        "members": {"interval": {"lower": 5, "upper": 0}},
        "pick": {"interval": {"lower": ["dt6_s"], "upper": []}},
        "fastest_feasible": {"time_s": 0.2896, "interval": lower},
    }
    write_json(run / "summary.json", PLAN_SUMMARY | {"decision_bounds": bounds})
    page = _Page(report_page.write(run).read_text())
    pairs = dict(zip(page.cells[::2], page.cells[1::2], strict=True))
    assert pairs["knot intervals at their lower bound, 0.01 s"] == (
        "the pick's 1, the fastest member's 2 (0.2896 s), on 5 members"
    )


def test_simulate_report_holds_the_errors(tmp_path):
    run = write_simulate_run(tmp_path / "sim")
    (run / "motion.mp4").write_bytes(b"")
    page = _Page(report_page.write(run).read_text())
    assert page.cells[:3] == ["axis", "RMSE", "max |error|"]
    assert page.cells[3:6] == ["x_mm", "20.0000", "20.0000"]
    assert "bounded" in page.cells
    assert page.sources == ["motion.mp4"], "the animation, as a video"


def test_report_needs_a_run_summary(tmp_path):
    with pytest.raises(InputError, match="summary.json"):
        report_page.write(tmp_path)
    (tmp_path / "summary.json").write_text('{"workspace": {}}')
    with pytest.raises(InputError, match="neither a plan"):
        report_page.write(tmp_path)


def test_cases_report_holds_each_cases_worst_axis_and_links(tmp_path):
    case = write_simulate_run(tmp_path / "case1")
    report_page.write(case)
    rmse = dict.fromkeys(SIMULATE_SUMMARY["rmse"], 0.1) | {"y_mm": 0.5}
    worse = SIMULATE_SUMMARY | {"rmse": rmse}
    summary = {"cases": {"case1": worse}, "not_run": {"case4": "needs hexjax plan output"}}
    write_json(tmp_path / "summary.json", summary)
    page = _Page(report_page.write(tmp_path).read_text())
    row = page.cells[7:14]
    assert row[:5] == ["case1", SIMULATE_SUMMARY["title"], "y_mm", "0.5000", "20.0000"], row
    assert row[-1] == "bounded"
    assert page.links == ["case1/report.html"]
    assert "case4 did not run: needs hexjax plan output" in (tmp_path / "report.html").read_text()


def _colour_area(shot: np.ndarray, rgb) -> int:
    return int(np.sum(np.all(np.abs(shot.astype(int) - rgb) <= 2, axis=-1)))


def test_report_in_a_headless_browser(tmp_path):
    browser = next((b for b in map(shutil.which, BROWSERS) if b), None)
    if browser is None:
        pytest.skip("no headless browser here (.ci/run installs Debian's chromium)")
    run = write_plan_run(tmp_path / "plan")
    images = {  # file: (size, colour), each its own colour, to find in the screenshot
        "pareto_front.png": ((400, 300), (255, 0, 255)),
        "task_space.png": ((300, 200), (0, 200, 0)),
        "animation.gif": ((240, 180), (255, 200, 0)),
    }
    for name, (size, rgb) in images.items():
        _solid_png(run / name, size, rgb)
    report = report_page.write(run)
    shot = tmp_path / "shot.png"
    subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--force-color-profile=srgb",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=1400,1400",
            f"--screenshot={shot}",
            report.resolve().as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    pixels = np.asarray(Image.open(shot).convert("RGB"))
    assert pixels.std() > 20, "a blank screenshot"
    assert _colour_area(pixels, HEADER_RGB) > 3000, "the table's heading row is not shown"
    for name, (size, rgb) in images.items():
        area = _colour_area(pixels, rgb)
        assert area >= 0.95 * size[0] * size[1], f"{name}: {area} px of its {size} shown"
