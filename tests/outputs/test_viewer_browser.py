"""The viewer page end to end in headless Chromium: the window.meteorViewer contract, the
game's blend, pause/seek, a module that fails to load, and the "ALPHA" hair of character 17
drawn as the CPU preview draws it (face not covered)."""
from __future__ import annotations

import io
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Tuple

import numpy as np
import pytest

from meteor_anim.outputs.viewer import Site, ViewerServer, build_site, make_server

from .browser import Page, data_url_image, folder_with_17, launch

#: a pose of P0 played from its own frames (a walk loop: bones and root move)
MOVING = 140


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    yield from launch()


@pytest.fixture(scope="module")
def studio_folder(synth_folder: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return folder_with_17(synth_folder, tmp_path_factory.mktemp("studio") / "game")


@pytest.fixture(scope="module")
def site(studio_folder: Path) -> Site:
    return build_site(studio_folder, 0)


@pytest.fixture(scope="module")
def server(site: Site) -> Iterator[ViewerServer]:
    srv = make_server(site, "127.0.0.1", 0)
    srv.start()
    try:
        yield srv
    finally:
        srv.stop()


@pytest.fixture(scope="module")
def page(browser: Any, server: ViewerServer) -> Iterator[Page]:
    """One page for the module (loading the model in software WebGL takes seconds); each
    test sets up the state it checks."""
    p = Page(browser, server.url)
    try:
        p.ready()
        yield p
    finally:
        p.close()


def test_contract_characters_poses_and_select(page: Page, site: Site) -> None:
    cat = site.catalogue
    assert cat is not None
    assert page.js("() => window.meteorViewer.characters()") == cat.numbers == [0, 1, 17]
    poses = page.js("() => window.meteorViewer.poses()")
    table = cat.pose_table(0)
    assert [p["id"] for p in poses] == [p["id"] for p in table["poses"]] and len(poses) == 574
    for p, row in zip(poses, table["poses"]):
        assert set(p) == {"id", "name", "duration", "loop", "playable"}
        assert p["name"] == row["name"] and p["duration"] == row["duration"] and p["playable"] == row["shown"]
        assert p["loop"] == (None if row["loop"] is None else [row["loop"]["start_time"], row["loop"]["end_time"]])
    st = page.js("() => window.meteorViewer.select(1)")
    assert st["character"] == 1 and page.js("() => window.meteorViewer.state()")["character"] == 1
    assert len(page.js("() => window.meteorViewer.poses()")) == len(cat.pose_table(1)["poses"])
    with pytest.raises(Exception, match="no character 5"):
        page.js("() => window.meteorViewer.select(5)")
    assert page.errors() == []


def test_canvas_changes_while_playing(page: Page) -> None:
    page.js("id => window.meteorViewer.play(id, {blend: 0})", MOVING)
    canvas = page.page.locator("#stage canvas")
    a = canvas.screenshot()
    page.page.wait_for_timeout(500)
    b = canvas.screenshot()
    from PIL import Image
    ia = np.asarray(Image.open(io.BytesIO(a)).convert("L"), np.int16)
    ib = np.asarray(Image.open(io.BytesIO(b)).convert("L"), np.int16)
    assert ia.shape == ib.shape and (np.abs(ia - ib) > 8).sum() > 200
    st = page.js("() => window.meteorViewer.state()")
    assert st["pose"] == MOVING and st["playing"] and st["time"] > 0
    assert page.errors() == []


def test_blend_pause_seek_and_speed(page: Page) -> None:
    v = "window.meteorViewer"
    for attempt in range(3):
        # the page's clock is wall time: on a loaded machine a call can take longer than the
        # 0.6 s blend itself, so an attempt whose 150 ms reading came too late is repeated
        page.js(f"() => {v}.play(0, {{blend: 0}})")
        page.page.wait_for_timeout(300)
        t0 = time.monotonic()
        st = page.js(f"id => {v}.play(id, {{blend: 0.6}})", MOVING)
        assert st["pose"] == MOVING and st["blending"] and st["blend_weight"] < 0.1 + (time.monotonic() - t0) / 0.6
        page.page.wait_for_timeout(max(0, int(150 - 1000 * (time.monotonic() - t0))))
        st = page.js(f"() => {v}.state()")
        if time.monotonic() - t0 < 0.5:
            break
    assert st["blending"] and 0 < st["blend_weight"] < 1, st
    page.page.wait_for_timeout(max(0, int(1200 - 1000 * (time.monotonic() - t0))))
    st = page.js(f"() => {v}.state()")
    assert not st["blending"] and st["blend_weight"] == 0 and st["time"] > 0, st
    # the game's freeze: during the blend the new pose's clock stands at its entry frame
    t_freeze = time.monotonic()
    table_entry = page.js(f"id => {v}.play(id, {{blend: 0.5, mode: 'freeze'}})", 0)
    assert table_entry["blending"]
    page.page.wait_for_timeout(200)
    frozen = page.js(f"() => {v}.state()")
    # still blending unless the machine took the whole 0.5 s; while blending the clock stands still
    assert frozen["blending"] or time.monotonic() - t_freeze >= 0.5, frozen
    if frozen["blending"]:
        assert frozen["time"] == table_entry["time"]
    # pause holds the time; seek lands exactly; speed is reported
    held = page.js(f"() => {v}.pause()")
    page.page.wait_for_timeout(300)
    assert page.js(f"() => {v}.state()")["time"] == held["time"] and not held["playing"]
    assert page.js(f"() => {v}.seek(0.5)")["time"] == 0.5
    assert page.js(f"() => {v}.state()")["time"] == 0.5
    assert page.js(f"() => {v}.setSpeed(0.25)")["speed"] == 0.25
    t_resume = time.monotonic()
    st = page.js(f"() => {v}.resume()")
    assert st["playing"]
    page.page.wait_for_timeout(400)
    now = page.js(f"() => {v}.state()")["time"]
    elapsed = time.monotonic() - t_resume        # wall time the page can have played, at most
    assert 0.5 < now <= 0.5 + 0.25 * elapsed + 1e-3, (now, elapsed)
    for mode in ("crossfade", "inertialize"):
        st = page.js(f"([id, m]) => {v}.play(id, {{blend: 0.4, mode: m}})", [MOVING, mode])
        assert st["blending"]
    with pytest.raises(Exception, match="cannot play"):
        unplayable = next(p["id"] for p in page.js(f"() => {v}.poses()") if not p["playable"])
        page.js(f"id => {v}.play(id)", unplayable)
    assert page.errors() == []


def test_pose_list_search_and_timeline_tracks(page: Page, site: Site) -> None:
    pg = page.page
    pg.fill("#search", "140")
    visible = pg.locator("#poses .pose:visible")
    assert visible.count() >= 1 and all("140" in t for t in visible.all_inner_texts())
    pg.locator('#poses .pose[data-id="140"]').click()
    assert page.js("() => window.meteorViewer.state()")["pose"] == 140
    tracks = pg.locator("#tracks .track")
    assert tracks.count() == 6
    assert pg.locator('#tracks .track[data-track="loop"] .span').count() == 1
    # a pose with attack windows shows them with their bones
    table = site.catalogue.pose_table(0) if site.catalogue else {}
    attack = next(p for p in table["poses"] if p["shown"] and p["windows"]["attack"] and p["windows"]["next_pose"]
                  and p["windows"]["drag"] and p["windows"]["blend"])
    page.js("id => window.meteorViewer.play(id, {blend: 0})", attack["id"])
    w, d = attack["windows"], attack["duration"]

    def lefts(track: str) -> list:
        loc = pg.locator(f'#tracks .track[data-track="{track}"] .span')
        return [round(float(loc.nth(i).evaluate("e => e.style.left").rstrip("%")) * d / 100, 4)
                for i in range(loc.count())]
    # the tracks are the game's windows, at their times (model.timing, sent by the server)
    assert lefts("attacks") == [round(a[0], 4) for a in w["attack"]]
    assert lefts("blend") == [round(b[0], 4) for b in w["blend"]]
    assert lefts("next pose") == [round(w["next_pose"][0], 4)]
    assert lefts("drag") == [round(w["drag"][0], 4)]
    assert len(lefts("speed")) == len(attack["segments"])
    spans = pg.locator('#tracks .track[data-track="attacks"] .span')
    assert w["attack"][0][2][0] in spans.first.get_attribute("title")
    assert page.errors() == []


def test_a_module_that_fails_to_load_is_named_on_the_page(browser: Any, site: Site) -> None:
    from dataclasses import replace
    routes = {k: v for k, v in site.routes.items() if not k.endswith("GLTFLoader.js")}
    broken = replace(site, routes=routes)
    srv = make_server(broken, "127.0.0.1", 0)
    srv.start()
    try:
        p = Page(browser, srv.url)
        try:
            p.page.wait_for_function("() => window.meteorViewerError", timeout=30000)
            text = p.page.locator("#status").inner_text()
            assert "could not start" in text and "GLTFLoader" in text and "failed to load" in text
        finally:
            p.close()
    finally:
        srv.stop()


def test_character_17_face_is_not_covered_by_hair(page: Page, site: Site) -> None:
    """The browser's front view of p17 against the CPU preview (which alpha-tests "ALPHA"
    materials at 0.5): same silhouette, and the face's skin pixels are skin in both."""
    from meteor_anim.model.character import load_character
    from meteor_anim.outputs.preview import BACKGROUND, PreviewOptions, render
    assert site.catalogue is not None
    page.js("() => window.meteorViewer.select(17)")
    page.js("() => { const v = window.meteorViewer; v.play(0, {blend: 0}); v.pause(); v.seek(0); }")
    web = data_url_image(page.js("() => window.meteorViewer.snapshot({view: 'front', size: 512})")).astype(int)
    ch = load_character(site.catalogue.folder, 17)
    assert any(m.alpha_blend for m in ch.mesh.materials)
    cpu = render(ch, pose=0, time=0.0, options=PreviewOptions(size=512, supersample=1, ground=False, pitch=0.0))[..., :3]
    cpu = cpu.astype(int)
    bg = np.array(BACKGROUND[:3])
    s_cpu = np.abs(cpu - bg).sum(-1) > 12
    s_web = np.abs(web - bg).sum(-1) > 12
    assert (s_cpu & s_web).sum() / (s_cpu | s_web).sum() > 0.95

    def skin(im: np.ndarray) -> np.ndarray:
        r, g, b = im[..., 0], im[..., 1], im[..., 2]
        return (r > g) & (g >= b) & (r - b > 25) & (r > 70)
    ys = np.nonzero(s_cpu)[0]
    head = np.zeros_like(s_cpu)
    head[ys.min():ys.min() + int(0.16 * (ys.max() - ys.min()))] = True
    face = skin(cpu) & head
    assert face.sum() > 300                       # the face shows in the CPU preview
    assert (skin(web) & face).sum() / face.sum() > 0.85
    assert page.errors() == []


def test_overlays_names_on_hover_lod_wireframe_and_screenshot(page: Page, site: Site) -> None:
    v = "window.meteorViewer"
    page.js(f"() => {v}.select(0)")
    page.js(f"id => {{ {v}.play(id, {{blend: 0}}); {v}.pause(); }}", MOVING)
    st = page.js(f"() => {v}.overlay({{skeleton: true}})")
    assert st["skeleton"] and st["lod"] == "full" and st["triangles"] == 1482
    marks = page.js(f"() => {v}.markers()")
    assert site.catalogue is not None
    nodes = site.catalogue.pose_table(0)["nodes"]
    assert sorted(m["label"] for m in marks) == sorted(f"{n['name']} ({n['kind']})" for n in nodes)
    top = next(m for m in marks if m["label"].startswith("d_top"))
    page.page.mouse.move(top["x"], top["y"])
    page.page.wait_for_timeout(100)
    tip = page.page.locator("#tip")
    assert tip.is_visible() and tip.inner_text() == "d_top (dummy)"
    st = page.js(f"() => {v}.overlay({{lod: '300', wireframe: true}})")
    assert st["lod"] == "300" and st["wireframe"] and st["triangles"] < 1482
    assert page.js(f"() => {v}.state()")["pose"] == MOVING         # the pose carries over
    with page.page.expect_download() as dl:
        page.page.click("#shot")
    assert dl.value.suggested_filename.startswith(f"p0_pose{MOVING}_") and dl.value.suggested_filename.endswith(".png")
    page.js(f"() => {v}.overlay({{lod: 'full', wireframe: false, skeleton: false}})")
    assert not page.page.locator("#tip").is_visible()
    assert page.errors() == []


def test_root_motion_moves_the_character_or_keeps_it_in_place(page: Page) -> None:
    v = "window.meteorViewer"
    page.js(f"() => {v}.select(0)")
    travel = {}
    walk = 23     # a pose of the synthetic character.amb whose d_base walks along +X
    for on in (True, False):
        page.js(f"on => {v}.overlay({{rootMotion: on}})", on)
        page.js(f"id => {{ {v}.play(id, {{blend: 0}}); {v}.pause(); {v}.seek(0); }}", walk)
        a = page.js(f"() => {v}.overlay()")
        page.js(f"() => {v}.seek(1e9)")
        b = page.js(f"() => {v}.overlay()")
        travel[on] = float(np.hypot(b["position"][0] - a["position"][0], b["position"][2] - a["position"][2]))
        assert b["position"][1] == 0                       # d_base's height stays in the skeleton
    assert travel[True] > 0.2 * a["height"] and travel[False] == 0, travel   # walks over the grid / in place
    page.js(f"() => {v}.overlay({{rootMotion: true}})")
    assert page.errors() == []


def test_inertialization_is_the_players_and_no_transition_pops(page: Page) -> None:
    """The page's Bollo curve equals meteor_anim.play.blend's; at the switch every mode shows
    the pose that was on screen (markers within a pixel), and the new pose once it is over."""
    from meteor_anim.play.blend import bollo_coefficients
    rng = np.random.default_rng(7)
    cases = [[float(rng.uniform(0, 2)), float(rng.uniform(-8, 8)), float(rng.uniform(0.05, 1))] for _ in range(40)]
    cases += [[0.0, -1.0, 0.3], [1.0, 0.0, 0.0], [0.5, -100.0, 0.5]]
    got = page.js("async (cases) => { const b = await import('/blend.js');"
                  " return cases.map(([x, v, t]) => b.bolloCoefficients(x, v, t)); }", cases)
    want = bollo_coefficients(*(np.array(c) for c in zip(*cases)))
    assert np.allclose(np.array(got, dtype=float), want, rtol=1e-9, atol=1e-9)
    v = "window.meteorViewer"
    page.js(f"() => {v}.select(0)")
    for mode in ("freeze", "crossfade", "inertialize"):
        page.js(f"id => {{ {v}.play(id, {{blend: 0}}); {v}.seek(0.4); }}", MOVING)
        page.page.wait_for_timeout(100)
        before = page.js(f"() => {{ {v}.pause(); return {v}.markers(); }}")
        page.js(f"m => {{ {v}.play(22, {{blend: 0.8, mode: m}}); {v}.pause(); }}", mode)
        at = page.js(f"() => {v}.markers()")
        gap = max(np.hypot(a["x"] - b["x"], a["y"] - b["y"]) for a, b in zip(at, before))
        assert gap < 1.5, (mode, gap)
        page.js(f"() => {v}.seek(0.3)")                    # ends the blend: the new pose alone
        done = page.js(f"() => {v}.markers()")
        assert max(np.hypot(a["x"] - b["x"], a["y"] - b["y"]) for a, b in zip(done, before)) > 3, mode
    assert page.errors() == []


@contextmanager
def _fresh_page(browser: Any, folder: Path) -> Iterator[Tuple[Page, ViewerServer]]:
    """A page, ready, on a server of its own for ``folder`` (character 0)."""
    srv = make_server(build_site(folder, 0), "127.0.0.1", 0)
    srv.start()
    try:
        p = Page(browser, srv.url)
        try:
            p.ready()
            yield p, srv
        finally:
            p.close()
    finally:
        srv.stop()


def test_the_generated_sample_plays_without_game_data(browser: Any, sample_folder: Path) -> None:
    """No game files needed: the sample character's walk loops the game's way and its root
    motion accumulates over the grid (never steps back at the loop), and its attack shows
    every track."""
    with _fresh_page(browser, sample_folder) as (p, _):
        v = "window.meteorViewer"
        assert p.js(f"() => {v}.characters()") == [0]
        names = {q["id"]: q["name"] for q in p.js(f"() => {v}.poses()")}
        assert names[140] == "走路" and names[295] == "輕擊右揮"
        p.js(f"() => {{ {v}.play(140, {{blend: 0}}); {v}.setSpeed(4); }}")
        seen = []
        for _ in range(8):                     # 8 x 0.25 s at speed 4: 8 s of walking, 4 cycles
            p.page.wait_for_timeout(250)
            seen.append((p.js(f"() => {v}.state()")["time"], p.js(f"() => {v}.overlay()")["position"]))
        loop = next(q["loop"] for q in p.js(f"() => {v}.poses()") if q["id"] == 140)
        assert all(loop[0] - 1e-6 <= t <= loop[1] + 1e-6 for t, _ in seen[2:])   # the game's loop
        dist = [float(np.hypot(pos[0], pos[2])) for _, pos in seen]
        assert all(b >= a - 1e-6 for a, b in zip(dist, dist[1:])) and dist[-1] > dist[0] + 1.0, dist
        p.js(f"() => {{ {v}.setSpeed(1); {v}.play(295, {{blend: 0}}); }}")
        for track in ("speed", "blend", "attacks", "next pose", "drag"):
            assert p.page.locator(f'#tracks .track[data-track="{track}"] .span').count() >= 1, track
        assert p.errors() == []


def test_chinese_pose_names_are_drawn_with_the_shipped_font(browser: Any, sample_folder: Path) -> None:
    """On a machine without CJK fonts (this one) the pose names were empty boxes: the page
    now falls back to the shipped Noto Sans SC pieces, fetching only those the names on
    screen need, all from this server."""
    with _fresh_page(browser, sample_folder) as (p, srv):
        p.page.wait_for_function("() => document.fonts.status === 'loaded'", timeout=30000)
        faces = p.js("() => [...document.fonts].filter(f => f.family.includes('Meteor CJK'))"
                     ".map(f => f.status)")
        assert "loaded" in faces
        name = p.page.locator('#poses .pose[data-id="140"]').inner_text()
        assert "走路" in name
        assert p.js("() => document.fonts.check('13px \"Meteor CJK\"', '走路')")
        # real glyphs: two different characters draw differently (missing ones are the same box)
        differ = p.js("""() => { const c = document.createElement('canvas'); c.width = 40; c.height = 40;
            const g = c.getContext('2d'); const px = (ch) => { g.clearRect(0, 0, 40, 40);
              g.font = "32px 'Meteor CJK'"; g.fillText(ch, 2, 34); return g.getImageData(0, 0, 40, 40).data.join(); };
            const a = px('走'), b = px('路'); return a !== b && /[1-9]/.test(a); }""")
        assert differ
        # and in the list itself: two names of two characters each look different (boxes
        # would be the same picture; Chromium kept the boxes of the first rows drawn
        # before their piece arrived until the page set the names again)
        p.page.wait_for_timeout(300)
        shots = [p.page.locator(f'#poses .pose[data-id="{i}"] > span').first.screenshot() for i in (0, 151)]
        names = {q["id"]: q["name"] for q in p.js("() => window.meteorViewer.poses()")}
        assert len(names[0]) == len(names[151]) == 2 and shots[0] != shots[1]
        pieces = [u for u in p.requests if "/vendor/fonts/" in u and u.endswith(".woff2")]
        assert 1 <= len(pieces) < len(faces) / 2, pieces       # only the pieces the names need
        assert all(u.startswith(srv.url.rstrip("/")) for u in pieces)
        assert p.errors() == []
