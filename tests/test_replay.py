"""`tdetsm view`: the replay page of saved runs.

In a real browser (Playwright driving the system's Chromium, headless): every link's world
matrix on the page equals Pinocchio's forward kinematics of the saved q at the frame's stored
instant, the joints marked stuck are those whose saved qd is exactly 0, the tool's point is
desired + K (actual - desired), the canvas is drawn, and the page asks for nothing beyond its
own file.  These skip, saying why, only where Playwright or a Chromium cannot be found.

Without a browser: the page holds no network address and its CSP admits exactly its inline
script and style, the frames are saved samples, K follows its rule, a 20 s PUMA page stays
under its bound, meshes are embedded or fall back to capsules with a note, and every
refusal of `view` is one line, exit 2, nothing written.
"""

from __future__ import annotations

import base64
import hashlib
import io
import json
import math
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_cli import tdetsm

from tdetsm_cli import load_scenario, simulate
from tdetsm_cli.faces.replay import nice_floor, replay_html, write_replay
from tdetsm_cli.results.batchfile import Run
from tdetsm_cli.results.saved import load_saved, save_run
from tdetsm_cli.scenario.paths import data_dir

# Link matrices: the page holds Pinocchio's joint poses as float64 and composes
# oMi * placement in float64, as Pinocchio does; the bound allows a few units of the last
# place on coordinates of about 1 m (2e-16 each), far below anything a float32 step would
# leave (6e-8).  Seen: 0, bit for bit.
TRANSFORM_TOL = 1e-12
# The tool's point: the desired position and the error are stored float32 (for the GPU):
# 6e-8 relative on positions under 2 m is 1.2e-7 m, and the error's own rounding times K
# is smaller still at the K used here.
TIP_TOL = 1e-6  # m
PUMA_20S_BOUND = 1_000_000  # bytes, the page of one default puma run (21 s); seen: 580 kB
UR5_BOUND = 3_000_000  # bytes, a 1.5 s ur5 run with its URDF meshes; seen: 1.7 MB


SHORT = {"run.duration": 0.2}


def save(folder: Path, scenario: str, controller: str, over: dict) -> Path:
    sc = load_scenario(scenario, over)
    res = simulate(sc, controller)
    run = Run(
        run_id=folder.name,
        scenario=scenario,
        path=str(sc.path),
        controller=controller,
        seed=sc.seed,
        params={},
        overrides=dict(over, **{"run.seed": sc.seed}),
    )
    return save_run(folder, sc, res, run)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Short saved runs: the puma (2 s after its 1 s hold) with two controllers, the
    planar_2dof through `track`, the ur5 (URDF meshes)."""
    tmp = tmp_path_factory.mktemp("replay_runs")
    return {
        "tsm": save(tmp / "tsm", "puma", "tsm", {"run.duration": 2.0}),
        "hsia": save(tmp / "hsia", "puma", "hsia", {"run.duration": 2.0}),
        "planar": save(
            tmp / "planar", "track", "tsm", {"robot.urdf": "planar_2dof", "run.duration": 2.0}
        ),
        "ur5": save(tmp / "ur5", "track", "tsm", {"robot.urdf": "ur5", "run.duration": 1.0}),
    }


def page_data(text: str) -> dict:
    m = re.search(r'<script id="tdetsm-data" type="application/json">(.*?)</script>', text, re.S)
    assert m, "no data block"
    return json.loads(m.group(1))


def decode(b64: str, dtype) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype=np.dtype(dtype).newbyteorder("<"))


def fk(sc, q: np.ndarray) -> pin.Data:
    data = sc.robot.model.createData()
    pin.framesForwardKinematics(sc.robot.model, data, q)
    return data


# ---------------------------------------------------------------------------- the browser


def _chromium() -> str | None:
    for candidate in (
        "/usr/bin/chromium",
        *(shutil.which(n) for n in ("chromium", "chromium-browser")),
    ):
        if candidate and Path(candidate).is_file():
            return candidate
    return None


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="Playwright is not installed (pip install playwright)"
    )
    exe = _chromium()
    if exe is None:
        pytest.skip("no Chromium found (/usr/bin/chromium or chromium on PATH)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, headless=True)
        yield b
        b.close()


class Page:
    """A replay page open in the browser, with every request, failed request, page error
    and console error it caused."""

    def __init__(self, browser, path: Path):
        self.url = path.resolve().as_uri()
        self.page = browser.new_page(viewport={"width": 960, "height": 640})
        self.requests: list[str] = []
        self.failed: list[str] = []
        self.errors: list[str] = []
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("requestfailed", lambda r: self.failed.append(r.url))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.goto(self.url)
        self.page.wait_for_function("window.tdetsmReady === true", timeout=10_000)

    def __call__(self, js: str):
        return self.page.evaluate(js)

    def clean(self) -> None:
        assert self.requests == [self.url], self.requests  # the file itself, nothing else
        assert self.failed == [] and self.errors == [], (self.failed, self.errors)


@pytest.fixture
def open_page(browser):
    pages = []

    def opener(path: Path) -> Page:
        pages.append(Page(browser, path))
        return pages[-1]

    yield opener
    for p in pages:
        p.page.close()


def check_transforms(page: Page, folders: list[Path], instants) -> float:
    """Seek to each instant; every link of every run against Pinocchio; the worst deviation."""
    loaded = [load_saved(f) for f in folders]
    fps = page("tdetsmInfo()")["fps"]
    worst = 0.0
    for want in instants:
        got = page(f"tdetsmSeek({float(want)!r})")
        info, mats = page("tdetsmInfo()"), page("tdetsmLinkTransforms()")
        assert got == info["runs"][0]["t"]
        for i, (_, a, sc) in enumerate(loaded):
            r = info["runs"][i]
            (k,) = np.flatnonzero(a["t"] == r["t"])  # a saved instant, exactly
            # the frame nearest to the instant asked: within half a frame and half a sample
            period = sc.gains.period
            assert abs(r["t"] - min(max(want, a["t"][0]), a["t"][-1])) <= 0.5 / fps + period
            data = fk(sc, a["q"][k])
            origin = np.array(r["origin"]).reshape(4, 4).T  # column-major
            assert set(mats[str(i)]) == set(r["links"]) and len(r["links"]) >= 3
            for name, m in mats[str(i)].items():
                want_m = (
                    origin
                    @ data.oMf[sc.robot.model.getFrameId(name, pin.FrameType.BODY)].homogeneous
                )
                worst = max(worst, float(np.abs(np.array(m).reshape(4, 4).T - want_m).max()))
    assert worst <= TRANSFORM_TOL, worst
    return worst


def test_links_are_pinocchios_forward_kinematics_side_by_side(runs, open_page, tmp_path):
    folders = [runs["hsia"], runs["tsm"], runs["planar"]]
    out = write_replay(folders, tmp_path / "replay.html")
    page = open_page(out)
    info = page("tdetsmInfo()")
    assert info["webgl"] and info["layout"] == "side"
    assert [r["robot"] for r in info["runs"]] == ["puma3", "puma3", "planar_2dof"]
    origins = [np.array(r["origin"]).reshape(4, 4).T for r in info["runs"]]
    assert all(np.array_equal(o[:3, :3], np.eye(3)) for o in origins)
    assert origins[0][0, 3] < origins[1][0, 3] < origins[2][0, 3]  # apart along x
    check_transforms(page, folders, (-0.73, 0.5, 1.9871))
    page.clean()


def test_ghosts_overlay_at_the_robots_own_world(runs, open_page, tmp_path):
    folders = [runs["hsia"], runs["tsm"]]
    page = open_page(write_replay(folders, tmp_path / "ghost.html", layout="ghost"))
    info = page("tdetsmInfo()")
    assert info["layout"] == "ghost"
    assert all(r["origin"] == np.eye(4).reshape(16).tolist() for r in info["runs"])
    check_transforms(page, folders, (0.0, 1.25, 2.0))
    page.page.select_option("#layout", "side")  # the control switches the layout
    assert page("tdetsmInfo()")["runs"][1]["origin"][12] > 0
    page.clean()


def test_stuck_joints_are_the_saved_zero_velocities(runs, open_page, tmp_path):
    folder = runs["planar"]
    _, a, _ = load_saved(folder)
    page = open_page(write_replay([folder], tmp_path / "stuck.html"))
    data = page_data((tmp_path / "stuck.html").read_text())
    shown = decode(data["runs"][0]["t"], np.float64)
    k_of = {t: k for k, t in enumerate(a["t"])}
    stuck_rows = [t for t in shown if np.any(a["qd"][k_of[t]] == 0.0)]
    moving_rows = [t for t in shown if np.all(a["qd"][k_of[t]] != 0.0)]
    assert stuck_rows and moving_rows  # the planar arm sticks at its rests
    for t in (stuck_rows[0], stuck_rows[len(stuck_rows) // 2], moving_rows[-1]):
        assert page(f"tdetsmSeek({float(t)!r})") == t
        want = (a["qd"][k_of[t]] == 0.0).tolist()
        assert page("tdetsmInfo()")["runs"][0]["stuck"] == want
    page.clean()


def test_the_tool_point_is_desired_plus_k_times_the_error(runs, open_page, tmp_path):
    folder = runs["hsia"]
    _, a, sc = load_saved(folder)
    page = open_page(write_replay([folder], tmp_path / "tip.html", magnify=50.0))
    fid = sc.robot.model.getFrameId("tool")  # the puma's: a joint-space scenario with a tool
    for want in (0.3, 1.6):
        t = page(f"tdetsmSeek({want})")
        (k,) = np.flatnonzero(a["t"] == t)
        desired = fk(sc, a["q_des"][k]).oMf[fid].translation.copy()
        actual = fk(sc, a["q"][k]).oMf[fid].translation.copy()
        tip = page("tdetsmInfo()")["runs"][0]["tip"]
        assert np.abs(np.array(tip["desired"]) - desired).max() < TIP_TOL
        assert (
            np.abs(np.array(tip["actual"]) - (desired + 50.0 * (actual - desired))).max() < TIP_TOL
        )
    page.page.fill("#magnify", "5")  # the page's input changes K
    page.page.dispatch_event("#magnify", "change")
    tip = page("tdetsmInfo()")["runs"][0]["tip"]
    assert page("tdetsmInfo()")["magnify"] == 5
    assert np.abs(np.array(tip["actual"]) - (desired + 5.0 * (actual - desired))).max() < TIP_TOL
    page.clean()


def test_the_canvas_is_drawn_in_the_runs_colours(runs, open_page, tmp_path):
    from PIL import Image

    page = open_page(write_replay([runs["hsia"], runs["tsm"]], tmp_path / "shot.html"))
    page("tdetsmSeek(1.0)")
    png = page.page.locator("#view").screenshot()
    px = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3).astype(float)
    assert px.std(axis=0).max() > 10  # not one flat colour
    assert len(np.unique(px, axis=0)) > 50  # shading, two arms, lines: many colours
    for colour in ("#0072B2", "#D55E00"):  # hsia's and tsm's (style.py), Lambert-shaded
        c = np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)], float)
        cos = px @ c / (np.linalg.norm(px, axis=1) * np.linalg.norm(c) + 1e-9)
        assert np.count_nonzero(cos > 0.995) > 200, colour  # the hue, at any brightness
    page.clean()


def test_playing_advances_the_time(runs, open_page, tmp_path):
    page = open_page(write_replay([runs["tsm"]], tmp_path / "play.html"))
    start = page("tdetsmSeek(-1)")
    page.page.select_option("#speed", "2")
    page.page.click("#play")
    page.page.wait_for_timeout(400)
    page.page.click("#play")  # pause
    info = page("tdetsmInfo()")
    assert info["runs"][0]["t"] > start + 0.2  # about 0.8 s of simulated time at 2x
    page.clean()


def test_urdf_meshes_are_drawn_and_placed(runs, open_page, tmp_path):
    out = write_replay([runs["ur5"]], tmp_path / "ur5.html")
    assert out.stat().st_size < UR5_BOUND
    page = open_page(out)
    info = page("tdetsmInfo()")
    assert info["runs"][0]["geometry"] == "meshes"
    check_transforms(page, [runs["ur5"]], (0.4, 0.9))
    page.clean()


# ---------------------------------------------------------------------------- the file


class Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.scripts: list[tuple[dict, str]] = []
        self._in: dict | None = None

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag in ("script", "style"):
            self._in = {"tag": tag, **dict(attrs)}
            self._text = ""

    def handle_data(self, data):
        if self._in is not None:
            self._text += data

    def handle_endtag(self, tag):
        if self._in is not None and tag == self._in["tag"]:
            self.scripts.append((self._in, self._text))
            self._in = None


def test_the_page_loads_nothing_and_its_csp_admits_only_its_own_code(runs):
    text = replay_html([runs["tsm"], runs["planar"]])
    assert not re.search(r"https?://|//[a-z0-9.-]+\.[a-z]{2,}/", text, re.I)
    tags = Tags()
    tags.feed(text)
    for tag, attrs in tags.tags:
        assert not {"src", "href", "srcset", "action", "data", "poster"} & set(attrs), tag
        assert tag not in ("link", "img", "iframe", "object", "embed", "base", "form"), tag
    (csp,) = [
        a["content"] for t, a in tags.tags if a.get("http-equiv") == "Content-Security-Policy"
    ]
    assert csp.startswith("default-src 'none';")
    code = [(a, body) for a, body in tags.scripts if a.get("type") != "application/json"]
    assert [a["tag"] for a, _ in code] == ["style", "script"]
    for a, body in code:
        digest = base64.b64encode(hashlib.sha256(body.encode()).digest()).decode()
        assert f"{a['tag']}-src 'sha256-{digest}'" in csp  # so that it runs, and only it
    assert "unsafe" not in csp


def test_frames_are_saved_samples_and_k_follows_its_rule(runs):
    folders = [runs["hsia"], runs["tsm"]]
    data = page_data(replay_html(folders, fps=60))
    errors, desired = [], []
    for folder, r in zip(folders, data["runs"], strict=True):
        _, a, _ = load_saved(folder)
        t = decode(r["t"], np.float64)
        assert np.isin(t, a["t"]).all() and t[0] == a["t"][0] and t[-1] == a["t"][-1]
        assert np.diff(t).max() <= 1 / 60 + 1e-3 and len(t) == 3 * 60 + 1  # 3 s, 1 ms samples
        errors.append(decode(r["error"], np.float32).reshape(-1, 3))
        desired.append(decode(r["desired"], np.float32).reshape(-1, 3))
    K = data["magnify"]
    assert nice_floor(K) == K and K >= 1  # 1, 2 or 5 x 10^k
    worst = max(np.linalg.norm(e, axis=1).max() for e in errors)
    every = np.vstack(desired)
    size = np.linalg.norm(every.max(axis=0) - every.min(axis=0))
    assert 0.04 * size < K * worst <= 0.1 * size * (1 + 1e-6)  # a tenth, rounded down
    assert data["runs"][0]["colour"] == "#0072B2" and data["runs"][1]["colour"] == "#D55E00"


def test_a_20_s_puma_page_stays_under_its_bound(tmp_path):
    folder = save(tmp_path / "tsm", "puma", "tsm", {})  # the default: 1 s hold + 20 s
    out = write_replay([folder], tmp_path / "puma.html")
    size = out.stat().st_size
    print(f"20 s puma replay: {size:,} bytes")
    assert 200_000 < size < PUMA_20S_BOUND  # the frames are in it, and they are all it holds
    assert page_data(out.read_text())["runs"][0]["frames"] == 21 * 60 + 1


def _urdf_with(tmp_path: Path, visual: str) -> Path:
    text = (data_dir("urdf") / "planar_2dof.urdf").read_text()
    text = text.replace('<link name="link2">', f'<link name="link2">\n    {visual}', 1)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    return path


def test_a_urdf_mesh_that_cannot_load_falls_back_to_capsules_with_a_note(tmp_path):
    urdf = _urdf_with(
        tmp_path, '<visual><geometry><mesh filename="missing.stl"/></geometry></visual>'
    )
    folder = save(
        tmp_path / "run", "sim-two", "tsm", {"robot.urdf": str(urdf), "run.duration": 0.2}
    )
    out = tdetsm("view", str(folder), "-o", str(tmp_path / "r.html"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    (note,) = out.stderr.splitlines()
    assert note.startswith("tdetsm: note: arm.urdf: drawn with capsules") and "missing.stl" in note
    robot = page_data((tmp_path / "r.html").read_text())["robots"][0]
    assert robot["source"] == "capsules" and robot["capsules"] and not robot["meshes"]


def test_urdf_primitives_and_stl_meshes_are_embedded(tmp_path):
    (tmp_path / "tet.stl").write_text(
        "solid t\nfacet normal 0 0 -1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\n"
        "vertex 0 0.1 0\nendloop\nendfacet\nfacet normal 0 -1 0\nouter loop\nvertex 0 0 0\n"
        "vertex 0 0 0.1\nvertex 0.1 0 0\nendloop\nendfacet\nendsolid t\n"
    )
    urdf = _urdf_with(
        tmp_path,
        '<visual><origin xyz="0.5 0 0"/><geometry><box size="1 0.1 0.1"/></geometry></visual>'
        '<visual><geometry><cylinder radius="0.05" length="0.4"/></geometry></visual>'
        '<visual><geometry><sphere radius="0.1"/></geometry></visual>'
        '<visual><geometry><mesh filename="tet.stl" scale="2 2 2"/></geometry></visual>',
    )
    folder = save(tmp_path / "run", "sim-two", "tsm", {"robot.urdf": str(urdf), **SHORT})
    robot = page_data(replay_html([folder], note=pytest.fail))["robots"][0]
    assert robot["source"] == "meshes" and not robot["capsules"]
    assert {robot["links"][m["link"]]["name"] for m in robot["meshes"]} == {"link2"}
    box, cylinder, ball, tet = robot["meshes"]
    assert box["placement"][12:15] == [0.5, 0.0, 0.0]  # in link2's frame
    assert len(decode(box["triangles"], np.uint16)) == 36  # 12 triangles
    for mesh, half in ((box, [0.5, 0.05, 0.05]), (cylinder, [0.05, 0.05, 0.2]), (ball, [0.1] * 3)):
        v = decode(mesh["vertices"], np.float32).reshape(-1, 3)
        assert np.allclose(v.max(axis=0), half) and np.allclose(v.min(axis=0), -np.array(half))
    v = decode(tet["vertices"], np.float32).reshape(-1, 3)
    assert np.allclose(v.max(axis=0), [0.2, 0.2, 0.2])  # the URDF's scale, applied once


# ---------------------------------------------------------------------------- refusals


def refused(tmp_path: Path, *args: str, output: Path | None = None) -> str:
    """`tdetsm view ARGS`: exit 2, one line on stderr, nothing on stdout, no page written."""
    output = output or tmp_path / "replay.html"
    before = set(output.parent.iterdir()) if output.parent.is_dir() else set()
    out = tdetsm("view", *args, "--output", str(output), cwd=tmp_path)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert out.stdout == "" and len(out.stderr.splitlines()) == 1, out.stderr
    assert out.stderr.startswith("tdetsm: error: "), out.stderr
    assert not output.exists()
    if output.parent.is_dir():
        assert set(output.parent.iterdir()) == before  # no temporary file left either
    return out.stderr


def test_view_refuses_a_folder_that_is_not_a_saved_run(runs, tmp_path):
    (tmp_path / "empty").mkdir()
    err = refused(tmp_path, str(runs["tsm"]), str(tmp_path / "empty"))
    assert "empty/run.json" in err
    broken = tmp_path / "broken"
    shutil.copytree(runs["tsm"], broken)
    meta = json.loads((broken / "run.json").read_text())
    meta["joints"] = ["a", "b", "c"]
    (broken / "run.json").write_text(json.dumps(meta))
    assert "joint_names" in refused(tmp_path, str(broken))  # saved.py's own checks
    assert "no such folder" in refused(tmp_path, str(tmp_path / "nothing"))


def test_view_refuses_a_run_whose_urdf_is_gone(tmp_path):
    urdf = tmp_path / "mine" / "arm.urdf"
    urdf.parent.mkdir()
    shutil.copy(data_dir("urdf") / "planar_2dof.urdf", urdf)
    folder = save(
        tmp_path / "run", "sim-two", "tsm", {"robot.urdf": str(urdf), "run.duration": 0.2}
    )
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    assert tdetsm("view", str(copy), cwd=tmp_path).returncode == 0  # it views while it is there
    (copy / "replay.html").unlink()
    urdf.unlink()
    err = refused(tmp_path, str(copy))
    assert "run.json: resolved:" in err and "robot.urdf" in err and str(urdf) in err


def test_view_refuses_an_output_it_cannot_write(runs, tmp_path):
    err = refused(tmp_path, str(runs["tsm"]), output=tmp_path / "no" / "such" / "r.html")
    assert "no folder" in err
    assert ".html" in refused(tmp_path, str(runs["tsm"]), output=tmp_path / "r.png")


def test_view_refuses_ghosts_of_different_robots(runs, tmp_path):
    err = refused(tmp_path, str(runs["tsm"]), str(runs["planar"]), "--layout", "ghost")
    assert "ghost" in err and "puma3" in err and "planar_2dof" in err
    out = tdetsm("view", str(runs["tsm"]), str(runs["planar"]), "-o", "r.html", cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.strip() == "r.html"  # side by side they may


@pytest.mark.parametrize(
    "option", [("--fps", "0"), ("--fps", "nan"), ("--magnify", "-1"), ("--magnify", "inf")]
)
def test_view_refuses_bad_numbers(runs, tmp_path, option):
    assert option[0] in refused(tmp_path, str(runs["tsm"]), *option)


def test_nice_floor():
    assert [nice_floor(x) for x in (1, 1.9, 2, 4.99, 5, 9.9, 10, 0.034, 7.5e5)] == [
        1, 1, 2, 2, 5, 5, 10, 0.02, 5e5,
    ]  # fmt: skip
    assert all(math.isclose(nice_floor(x), x) for x in (1e-3, 2e-7, 5e12))


def test_no_link_is_drawn_through_the_floor(runs, open_page, tmp_path):
    """The floor grid is the base plane, or, where a run reaches below it (the UR5 on
    `track` takes its tool under its base), the lowest point the run reaches (issue 23)."""
    from tdetsm_cli.results.saved import load_saved

    _, arrays, sc = load_saved(runs["ur5"])
    model = sc.robot.model
    data = model.createData()
    lowest = 0.0
    for q in arrays["q"][:: max(1, len(arrays["q"]) // 200)]:
        pin.forwardKinematics(model, data, q)
        lowest = min(lowest, min(float(m.translation[2]) for m in data.oMi[1:]))
    page = open_page(write_replay([runs["ur5"]], tmp_path / "ur5.html"))
    floor = page("tdetsmInfo()")["floor"]
    assert lowest < 0.0, lowest  # the run does go below its base: the case in hand
    # the grid under every joint (the page samples the links every 50th of the frames, the
    # tool's desired path at every frame)
    assert floor <= lowest + 0.005, (floor, lowest)
    puma = open_page(write_replay([runs["tsm"]], tmp_path / "puma.html"))
    assert puma("tdetsmInfo()")["floor"] == 0.0  # an arm that stays above its base plane
    page.clean()
    puma.clean()
