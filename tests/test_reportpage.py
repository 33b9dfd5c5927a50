"""The report page of ``tdetsm reproduce --html``: the numbers are the JSON's, every figure is
drawn and inline, nothing outside the page is referenced, every command it quotes is real, and
a page that cannot be written is refused before anything runs.

The reproduction runs once for the module (``page``): ``reproduce --json --html`` in this
process, so the page and the JSON come from one computation, as a user gets them.
"""

from __future__ import annotations

import base64
import io
import json
import math
import os
import shlex
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import matplotlib.image
import numpy as np
import pytest
from test_cli import tdetsm
from test_docs import check_command

from tdetsm_cli import load_scenario
from tdetsm_cli.faces import plots, reportcontent, reportpage
from tdetsm_cli.results import saved

PNG = b"\x89PNG\r\n\x1a\n"


class Page(HTMLParser):
    """What the tests read of the page: the numbered cells (by their data attributes), the
    images, the figures, every src and href, the quoted commands, the tags used."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.cells: list[dict] = []  # attributes of a numbered <td>, its text under "text"
        self.images: list[str] = []
        self.figures: list[str] = []
        self.links: list[str] = []  # every src and href
        self.commands: list[str] = []
        self.tags: set[str] = set()
        self.calibration: dict[str, list[str]] = {}  # scenario -> its row's cell texts
        self._text: list[str] | None = None
        self._into: str | None = None  # "cell", "cmd" or "calibration"
        self._row: str | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        for name in ("src", "href"):
            if name in a:
                self.links.append(a[name] or "")
        if tag == "img":
            self.images.append(a.get("src") or "")
        if tag == "figure":
            self.figures.append(a.get("data-figure") or "")
        if tag == "tr" and "data-calibration" in a:
            self._row = a["data-calibration"]
            self.calibration[self._row] = []
        if tag == "td" and "data-table" in a:
            self._into, self._text = "cell", []
            self.cells.append(a)
        elif tag == "td" and self._row is not None:
            self._into, self._text = "calibration", []
        if tag == "code" and a.get("class") == "cmd":
            self._into, self._text = "cmd", []

    def handle_data(self, data):
        if self._text is not None:
            self._text.append(data)

    def handle_endtag(self, tag):
        if tag == "tr":
            self._row = None
        if self._text is None:
            return
        text = "".join(self._text)
        if tag == "td" and self._into == "cell":
            self.cells[-1]["text"] = text
        elif tag == "td" and self._into == "calibration":
            self.calibration[self._row].append(text)  # type: ignore[index]
        elif tag == "code" and self._into == "cmd":
            self.commands.append(text)
        else:
            return
        self._text, self._into = None, None


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    folder = tmp_path_factory.mktemp("page")
    out = tdetsm("reproduce", "--json", "--html", "report.html", "--workers", "2", cwd=folder)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)  # with --html, stdout is still one JSON object
    text = (folder / "report.html").read_text(encoding="utf-8")
    parsed = Page()
    parsed.feed(text)
    parsed.close()
    return SimpleNamespace(rep=rep, text=text, html=parsed, folder=folder)


def four(x: float) -> str:
    """4 significant digits, trailing zeros kept: what the page prints of our RMS."""
    return f"{x:#.4g}".rstrip(".")


def cell(page, table: str, row: int, column: str, quantity: str) -> dict:
    found = [
        c
        for c in page.html.cells
        if (c["data-table"], c["data-row"], c["data-column"], c["data-quantity"])
        == (table, str(row), column, quantity)
    ]
    assert len(found) == 1, (table, row, column, quantity, len(found))
    return found[0]


def test_json_and_page_come_together(page):
    """--json with --html: one JSON object, the reproduction's, saying where the page went;
    the page is complete and no temporary file is left beside it."""
    assert page.rep["html"] == "report.html"
    assert {"tables", "sweeps"} <= set(page.rep)
    assert page.text.startswith("<!DOCTYPE html>") and page.text.endswith("</html>\n")
    assert sorted(p.name for p in page.folder.iterdir()) == ["report.html"]


def test_every_table_cell_is_the_jsons(page):
    """Every number of every table is the JSON's: ours and the paper's, and ours / the
    paper's, in full in data-value, and to the printed digits in the text: 4 significant
    digits for ours (the terminal's tables print 4; the paper's values have 2 to 4), 3 for a
    ratio, the paper's as it prints them.  No cell is missing and none is extra."""
    tables = page.rep["tables"]
    assert [t["scenario"] for t in tables] == ["sim-two", "scara-circle", "scara-chaotic", "puma"]
    for t in tables:
        name, count = t["scenario"], 0
        for k, row in enumerate(t["rows"]):
            assert row["status"] == "ok", row
            for j, c in enumerate(t["columns"]):
                ours = cell(page, name, k, c, "ours")
                assert float(ours["data-value"]) == row["rms"][j]
                assert ours["text"] == four(row["rms"][j])
                count += 1
                paper = (row.get("paper_rms") or [None] * len(t["columns"]))[j]
                if paper is None:
                    continue
                theirs = cell(page, name, k, c, "paper")
                assert float(theirs["data-value"]) == paper and theirs["text"] == f"{paper:g}"
                ratio = cell(page, name, k, c, "ratio")
                assert float(ratio["data-value"]) == pytest.approx(row["rms"][j] / paper, 1e-15)
                assert ratio["text"] == f"{row['rms'][j] / paper:#.3g}".rstrip(".")
                count += 2
        assert count == sum(1 for x in page.html.cells if x["data-table"] == name)
    # Simulation Two has no paper numbers; Tables 2-5 have one per row and column
    assert sum(1 for x in page.html.cells if x["data-quantity"] == "paper") == 2 * 3 * 2 + 4 * 3


def test_every_sweep_cell_is_the_jsons(page):
    for s in page.rep["sweeps"]:
        key = f"sweep:{s['scenario']}"
        for i, row in enumerate(s["rms"]):
            for j, c in enumerate(s["columns"]):
                got = cell(page, key, i, c, "ours")
                assert float(got["data-value"]) == row[j] and got["text"] == four(row[j])
        assert sum(1 for x in page.html.cells if x["data-table"] == key) == len(s["values"]) * 2


def test_every_figure_is_embedded_and_drawn(page):
    """A figure per paper figure and table: each an inline PNG that decodes, of a plot's size,
    and not blank (a good share of its pixels inked, in several colours)."""
    want = {
        "tde-sim-one",
        "errors-sim-two",
        "errors-scara-circle",
        "errors-scara-chaotic",
        "errors-puma",
        "sweep-scara-circle",
        "sweep-scara-chaotic",
    }
    assert sorted(page.html.figures) == sorted(want)
    assert len(page.html.images) == len(want)
    for src in page.html.images:
        head, _, data = src.partition(",")
        assert head == "data:image/png;base64"
        raw = base64.b64decode(data, validate=True)
        assert raw.startswith(PNG)
        pixels = matplotlib.image.imread(io.BytesIO(raw), format="png")
        assert pixels.shape[0] > 200 and pixels.shape[1] > 400
        rgb = np.round(pixels[..., :3] * 255).astype(int)
        inked = np.any(rgb < 200, axis=-1).mean()
        assert 0.01 < inked < 0.9, inked
        assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 20


def test_nothing_outside_the_page_is_referenced(page):
    """No network, no other file: every src is a data: URI, every href an anchor of the page
    that exists; no script, no stylesheet link, no CSS import or url()."""
    ids = {a for a in page.html.figures}
    anchors = set()
    for part in page.text.split(' id="')[1:]:
        anchors.add(part.split('"', 1)[0])
    assert ids <= anchors
    for link in page.html.links:
        assert link.startswith("data:image/png;base64,") or (
            link.startswith("#") and link[1:] in anchors
        ), link[:80]
    assert not {"script", "link", "iframe", "object", "embed"} & page.html.tags
    lowered = page.text.lower()
    for needle in ("http://", "https://", "@import", "url(", 'src="//', 'href="//'):
        assert needle not in lowered, needle


def test_every_quoted_command_is_real(page):
    """The commands the page quotes name real commands and options (test_docs's checker),
    and each item has one: the tables, the sweeps, the figures, the fits, the page."""
    commands = page.html.commands
    assert len(commands) >= 20
    problems = [p for c in commands for p in check_command("report.html", shlex.split(c))]
    assert not problems, "\n".join(problems)
    for expected in (
        "tdetsm reproduce --html report.html",
        "tdetsm compare puma --payload 2.15",
        "tdetsm sweep scara-circle --gamma 0:1:0.1",
        "tdetsm sweep scara-chaotic --gamma 0:1:0.1",
        "tdetsm plot runs/sim-one-soft runs/sim-one runs/sim-one-jin --kind tde",
        "tdetsm calibrate scara-chaotic",
    ):
        assert expected in commands, expected


def test_the_calibration_is_the_scenarios_fit(page):
    """The fitted Coulomb and breakaway levels are the scenario files', and the Hsia row beside
    them is the reproduction's, within its 4 printed digits of the paper's."""
    assert sorted(page.html.calibration) == ["puma", "scara-chaotic", "scara-circle"]
    tables = {t["scenario"]: t for t in page.rep["tables"]}
    for name, cells in page.html.calibration.items():
        sc = load_scenario(name)
        fc, fs, hsia, paper, residual = (c.split(", ") for c in cells[:5])
        assert [float(x) for x in fc] == pytest.approx(sc.friction.coulomb, rel=5e-4)
        assert [float(x) for x in fs] == pytest.approx(sc.friction.static, rel=5e-4)
        row = tables[name]["rows"][0]
        assert row["controller"] == "hsia"
        assert hsia == [four(x) for x in row["rms"]]
        assert [float(x) for x in paper] == sc.paper["rms"]["hsia"]
        for got, ours, theirs in zip(residual, row["rms"], sc.paper["rms"]["hsia"], strict=True):
            assert float(got.rstrip(" %")) == pytest.approx(100 * (ours / theirs - 1), abs=0.006)
            assert abs(float(got.rstrip(" %"))) < 1.0  # the fit holds: within 1 %


def test_the_choices_are_read_from_the_scenarios(page):
    """A few of the open settings, as the page shows them, against the loaded scenarios."""
    assert "<code>startup.hold</code> = 0 (sim-one); 1 (sim-two, scara-circle," in page.text
    assert f"<code>control.m_bar</code> = {load_scenario('sim-one').gains.m_bar[0]:g}" in page.text
    assert (
        "<code>F_s / F_c</code> = 1 (sim-one, sim-two); 1.3 (scara-circle, scara-chaotic); "
        "1.2 (puma)" in page.text
    )
    for key, value in saved.versions().items():
        assert f'<th scope="row">{key}</th><td>{value}</td>' in page.text


@pytest.mark.parametrize(
    "name, needle",
    [
        ("no-such-folder/report.html", "no folder"),
        ("report.txt", "must end in .html or .htm"),
    ],
)
def test_a_page_that_cannot_be_written_is_refused_before_anything_runs(
    tmp_path, monkeypatch, name, needle
):
    def never(*args, **kwargs):
        raise AssertionError("the reproduction ran")

    monkeypatch.setattr(reportcontent, "gather", never)
    out = tdetsm("reproduce", "--html", name, cwd=tmp_path)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.splitlines()
    assert len(lines) == 1 and "--html" in lines[0] and needle in lines[0], out.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_folder_is_refused(tmp_path):
    (tmp_path / "report.html").mkdir()
    out = tdetsm("reproduce", "--html", "report.html", cwd=tmp_path)
    assert out.returncode == 2 and "--html" in out.stderr and len(out.stderr.splitlines()) == 1
    with pytest.raises(reportpage.UserInputError, match="is a folder"):
        reportpage.check_path(tmp_path / "report.html")


def test_the_page_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    """A failure while writing leaves the page there before untouched and no temporary file."""
    target = tmp_path / "report.html"
    reportpage.write(target, "<p>before</p>")
    assert target.read_text() == "<p>before</p>"

    def full_disk(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(OSError) as exc:
        reportpage.write(target, "<p>after</p>")
    assert exc.value.filename == str(target)  # the CLI names the file
    assert target.read_text() == "<p>before</p>"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]


def test_a_run_in_memory_plots_as_its_saved_run(tmp_path):
    """plots.ResultRun, the page's adapter, gives the figures what a saved run gives them:
    the same arrays, the same description, the same curve labels."""
    from tdetsm_cli.loop.engines import simulate
    from tdetsm_cli.results.batchfile import Run

    sc = load_scenario("sim-one", {"run.duration": 0.3})
    res = simulate(sc, "jin")
    run = Run("single", "sim-one", str(sc.path), "jin", sc.seed, {}, {"run.seed": sc.seed})
    folder = saved.save_run(tmp_path / "sim-one", sc, res, run)
    on_disk, in_memory = plots.SavedRun(folder), plots.ResultRun(sc, res)
    for key in saved.SERIES:
        assert np.array_equal(on_disk.a[key], in_memory.a[key], equal_nan=True), key
    for key in in_memory.meta:
        assert on_disk.meta[key] == in_memory.meta[key] or key in ("overrides", "scenario_file")
    assert plots.labels([on_disk]) == plots.labels([in_memory]) == ["jin"]
    assert math.isfinite(float(np.nanmax(np.abs(in_memory.a["tde_error_hard"]))))
    assert Path(folder).name == in_memory.folder.name
