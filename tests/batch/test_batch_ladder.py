"""The batch's ladder (--ladder): report entries against the comparison functions called again on
the rung images, the core's rungs against the core's own renders, skipped rungs with their reason,
the page (its strip, chart and opening answer, parsed; and drawn by a browser), the printed answer;
and the ladder's page markup (phong_tools/batch/ladder_report.py) parsed back."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from phong_core import ladder as L
from phong_core.compare import compare
from tests.support.helpers import batch_report, run_batch

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "scripts" / "batch.py"
SCENES = ("05_phong_sum", "30_plain_sun_spot")



@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    out = tmp_path_factory.mktemp("ladder")
    p, report = batch_report([*(ROOT / "blend_scenes" / f"{s}.blend" for s in SCENES), "--out", out, "--resolution",
                              "64x36", "--shading", "phong", "--ladder", "--ladder-samples", "8"], out)
    return out, p.stdout, report


def _load(path):
    with np.load(path) as f:
        return f["rgba"]


def _scene(report, name):
    return next(s for s in report["scenes"] if s["scene"] == name)


def test_the_ladder_of_each_scene_has_every_rung_in_order_and_its_shares_sum_to_one(batch):
    out, _, report = batch
    assert report["settings"]["ladder"] is True and "native" in report["settings"]["against"]
    # the ladder's time is the scene's: in its split and the report's, beside the runs' parts
    assert all(_scene(report, n)["time_split"]["ladder"] > 0 for n in SCENES)
    assert report["time_split"]["ladder"] == pytest.approx(sum(_scene(report, n)["time_split"]["ladder"]
                                                               for n in SCENES))
    for name in SCENES:
        lad = _scene(report, name)["ladder"]["cycles"]
        assert lad["status"] == "ok"
        assert [r["key"] for r in lad["rungs"]] == list(L.KEYS)
        d = [r["d"] for r in lad["rungs"]]
        assert lad["total"] == d[-1] > 0
        assert [r["share"] for r in lad["rungs"][1:]] == pytest.approx([(d[k] - d[k - 1]) / d[-1]
                                                                      for k in range(1, len(d))])
        assert sum(r["share"] for r in lad["rungs"]) == pytest.approx(1.0)
        assert lad["samples"] == 8


def test_blender_rungs_measured_as_the_comparison_gives_them(batch):
    out, _, report = batch
    name = "30_plain_sun_spot"
    lad = _scene(report, name)["ladder"]["cycles"]
    folder = out / "scenes" / name / "cycles-ladder"
    base = _load(folder / "as_saved.npz")
    cs = _scene(report, name)["color_space"]
    prev = base
    for r in lad["rungs"][1:]:
        if r["side"] != "blender" or r["status"] != "rendered":
            continue
        img = _load(folder / f"{r['key']}.npz") if r["key"] != "isolated" else _load(
            out / "scenes" / name / "cycles-native" / "blender.npz")
        assert r["vs_as_saved"]["delta_e2000"]["mean"] == pytest.approx(compare(img, base, cs).delta_e2000["mean"])
        assert r["vs_previous"]["delta_e2000"]["max"] == pytest.approx(compare(img, prev, cs).delta_e2000["max"])
        if r["key"] != "isolated":
            seed1 = _load(folder / f"{r['key']}-seed1.npz")
            assert r["noise_floor"]["mean"] == pytest.approx(compare(img, seed1, cs).delta_e2000["mean"])
            alone = _load(folder / f"{r['key']}-alone.npz")
            assert r["alone"]["delta_e2000"]["mean"] == pytest.approx(compare(alone, base, cs).delta_e2000["mean"])
        prev = img


def test_the_core_rungs_are_the_cores_own_renders(batch):
    from phong_core import load_scene  # noqa: PLC0415
    from phong_core.imageio import read_image  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    out, _, report = batch
    name = "05_phong_sum"
    lad = _scene(report, name)["ladder"]["cycles"]
    scene = load_scene(out / "scenes" / name / "native" / "scene.json")
    renderer = Renderer(scene)
    images = {m: renderer.render(shading=m).rgba for m in ("phong", "gouraud", "flat")}
    by = {r["key"]: r for r in lad["rungs"]}
    bg = np.asarray(scene.background, dtype=np.float32)
    for key, mode in (("core_phong", "phong"), ("core_gouraud", "gouraud"), ("core_flat", "flat")):
        png = read_image(out / by[key]["image"]).astype(np.float64)
        shown = images[mode][..., :3] + (1.0 - images[mode][..., 3:4]) * bg
        srgb = np.where(shown <= 0.0031308, 12.92 * shown, 1.055 * np.clip(shown, 0.0031308, None) ** (1 / 2.4) - 0.055)
        assert np.abs(png[..., :3] - np.clip(srgb, 0, 1)).max() <= 1.0 / 255 + 1e-6, key
    # flat against Gouraud, core against core, as the comparison gives it
    expect = compare(images["flat"], images["gouraud"], scene.color_space).delta_e2000
    assert by["core_flat"]["vs_previous"]["delta_e2000"]["mean"] == pytest.approx(expect["mean"])
    assert by["core_flat"]["noise_floor"]["deterministic"]


def test_a_rung_the_file_does_not_need_is_skipped_with_its_reason_and_not_rendered(batch):
    out, _, report = batch
    for name in SCENES:
        by = {r["key"]: r for r in _scene(report, name)["ladder"]["cycles"]["rungs"]}
        assert by["no_camera"]["status"] == "skipped" and "depth of field" in by["no_camera"]["reason"]
        assert by["no_camera"]["share"] == 0.0
        assert not (out / "scenes" / name / "cycles-ladder" / "no_camera.npz").exists()
        side = _scene(report, name)["ladder"]["cycles"]["side"]
        assert [s["key"] for s in side] == ["core_shadows"]


def test_the_core_with_shadows_stands_beside_the_direct_light_rung(batch):
    """The side rung: the core's Phong with hard shadows (RenderSettings(shadows=True)) against
    Blender's direct-light rung, which keeps the file's shadows: its ΔE2000 is the comparison's of
    those two images (rendered again here), and the shadow darkens the core's image."""
    from phong_core import load_scene  # noqa: PLC0415
    from phong_core.render import Renderer  # noqa: PLC0415

    out, _, report = batch
    name = "30_plain_sun_spot"  # a ground that catches the objects' shadows
    (side,) = _scene(report, name)["ladder"]["cycles"]["side"]
    assert side["status"] == "ok" and side["against"] == "direct_only", side
    scene = load_scene(out / "scenes" / name / "native" / "scene.json")
    renderer = Renderer(scene)
    lit, shadowed = renderer.render(shading="phong").rgba, renderer.render(shading="phong", shadows=True).rgba
    assert shadowed[..., :3].sum() < lit[..., :3].sum() - 1.0  # the shadows are there
    blender = _load(out / "scenes" / name / "cycles-ladder" / "direct_only.npz")
    want = compare(blender, shadowed, scene.color_space).delta_e2000
    got = side["vs_against"]["delta_e2000"]
    # the batch's figure also leaves out pixels where the two show other surfaces (surface ids)
    assert got["mean"] == pytest.approx(want["mean"], rel=0.05) and got["max"] <= want["max"] + 1e-9
    assert (out / side["image"]).exists()


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def _parse(markup):
    p = _Tags()
    p.feed(markup)
    return p.tags


def test_the_page_opens_with_the_answer_and_has_each_ladders_strip_and_chart(batch):
    out, _, report = batch
    page = (out / "index.html").read_text()
    assert page.index("The answer") < page.index("Where the time went") < page.index("All runs")
    answer = page[page.index('class="overview answer"'):page.index("Where the time went")]
    assert sum(1 for t, a in _parse(answer) if t == "rect" and a.get("class") == "share") == len(L.KEYS) - 1
    links = [a["href"] for t, a in _parse(answer) if t == "a"]
    assert links and all(h.split("=", 1)[1] in SCENES for h in links)
    data = json.loads(re.search(r'<script id="report-data" type="application/json">(.*?)</script>', page, re.S)
                      .group(1))
    for section in data["scenes"]:
        lad = section["ladder"]["cycles"]
        bars = [a for t, a in _parse(lad["waterfall"]) if t == "rect" and a.get("class") == "step"]
        rendered = [r for r in _scene(report, section["scene"])["ladder"]["cycles"]["rungs"][1:]
                    if r["status"] == "rendered"]
        assert [a["data-rung"] for a in bars] == [r["key"] for r in rendered]
        tags = _parse(lad["strip"])
        assert sum(1 for t, _ in tags if t == "button") == len(L.KEYS)
        for t, a in tags:
            if t == "img":
                assert (out / a["src"]).is_file()
        assert len(lad["table"]) == 1 + len(L.KEYS)


# run in the page after it has drawn: the strip focused, arrow keys, then a hover; the strip's
# state after each (its data-k, the frame shown, the caption) into a <pre> the DOM dump carries
FLIP = """<script>window.addEventListener('load', function(){ setTimeout(function(){
  var strip = document.querySelector('.ladder-strip'), log = [];
  function state(){ var on = strip.querySelector('.frames>.on');
    return {k: strip.getAttribute('data-k'), on: on && on.getAttribute('data-k'), now: strip.querySelector('.now').textContent}; }
  function key(k){ document.dispatchEvent(new KeyboardEvent('keydown', {key: k, bubbles: true})); log.push(state()); }
  log.push(state()); strip.focus(); key('ArrowRight'); key('ArrowRight'); key('ArrowLeft'); key('ArrowLeft'); key('ArrowLeft');
  strip.querySelectorAll('.rungs button')[HOVER].dispatchEvent(new MouseEvent('mouseover', {bubbles: true})); log.push(state());
  var pre = document.createElement('pre'); pre.id = 'flip'; pre.textContent = JSON.stringify(log); document.body.appendChild(pre);
}, 200); });</script>"""


def test_a_browser_draws_the_strip_and_the_chart_and_flips_through_the_rungs(batch):
    """In headless chromium: one strip and one chart for the scene asked for; the arrow keys (on
    the focused strip) and a hover over a rung's name show that rung's frame and caption."""
    out, _, report = batch
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    assert chromium, "chromium is needed to draw the page"
    hover = L.KEYS.index("core_phong")
    page = (out / "index.html").read_text().replace("</body>", FLIP.replace("HOVER", str(hover)) + "</body>")
    (out / "flip.html").write_text(page)
    p = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=3000",
                        "--dump-dom", f"file://{(out / 'flip.html').resolve()}?scene={SCENES[0]}"],
                       capture_output=True, text=True, timeout=120)
    dom = p.stdout
    assert dom.count('class="ladder-strip"') == 1 and dom.count('class="waterfall"') == 1
    assert "what each approximation costs" in dom
    log = json.loads(re.search(r'<pre id="flip">(.*?)</pre>', dom, re.S).group(1).replace("&quot;", '"'))
    labels = [r["label"] for r in _scene(report, SCENES[0])["ladder"]["cycles"]["rungs"]]
    assert [s["on"] for s in log] == ["0", "1", "2", "1", "0", "0", str(hover)]  # the first rung is the floor
    assert all(s["k"] == s["on"] for s in log[1:])
    assert log[2]["now"].startswith(f"2. {L.KEYS[2]}") and labels[2] in log[2]["now"]
    assert log[-1]["now"].startswith(f"{hover}. core_phong") and labels[hover] in log[-1]["now"]


def test_the_answer_is_printed_at_the_end_of_the_batch(batch):
    _, stdout, _ = batch
    tail = stdout[stdout.index("The answer:"):]
    assert "cycles: parity" in tail and "costliest approximation" in tail and "median ΔE2000 p95" in tail
    assert tail.splitlines()[-1].startswith("2 scenes")


def test_ladder_refuses_native_as_is(tmp_path):
    p = run_batch([ROOT / "blend_scenes" / f"{SCENES[0]}.blend", "--out", tmp_path, "--ladder", "--against", "native",
                   "--native-as-is"])
    assert p.returncode == 2 and "--native-as-is" in p.stderr.strip().splitlines()[-1]


def test_the_waterfall_and_the_strip_have_a_bar_and_a_frame_per_rung():
    from phong_tools.batch import ladder_report  # noqa: PLC0415

    def img(v):
        return np.concatenate([np.full((8, 8, 3), v, np.float32), np.ones((8, 8, 1), np.float32)], axis=2)

    rungs = [{"key": k, "image": None if k == "no_camera" else img(0.5 - 0.03 * i),
              "seed1": None, "reason": "nothing to remove" if k == "no_camera" else None}
             for i, k in enumerate(L.KEYS)]
    stats = L.chain_stats(rungs, "Linear Rec.709")
    for r in stats["rungs"]:
        r["image"] = None if r["status"] == "skipped" else f"scenes/x/{r['key']}.png"
    tags = _parse(ladder_report.waterfall_svg(stats))
    steps = [a["data-rung"] for t, a in tags if t == "rect" and a.get("class") == "step"]
    assert steps == [r["key"] for r in stats["rungs"][1:] if r["status"] == "rendered"]
    tags = _parse(ladder_report.strip_html(stats))
    frames = [a for t, a in tags if a.get("data-k") is not None and t in ("img", "div")]
    buttons = [a for t, a in tags if t == "button"]
    assert len(frames) == len(buttons) == len(L.RUNGS)
    assert [a["src"] for a in frames if "src" in a] == [r["image"] for r in stats["rungs"] if r["image"]]
    rows = ladder_report.table_rows(stats)
    assert len(rows) == 1 + len(L.RUNGS) and "skipped: nothing to remove" in rows[2][-1]
