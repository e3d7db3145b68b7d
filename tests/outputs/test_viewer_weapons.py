"""The viewer's weapon picker (issue 23): window.meteorViewer.weapons(), setWeapon(name|null),
state().weapon; the character's own weapon first; the weapon hangs under the hand."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest

from meteor_anim.outputs.viewer import build_site, make_server
from tests.outputs.browser import Page, data_url_image, launch

V = "window.meteorViewer"


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    yield from launch()


def _page(browser: Any, folder: Path, character: int = 0):
    srv = make_server(build_site(folder, character), "127.0.0.1", 0)
    srv.start()
    p = Page(browser, srv.url)
    p.ready()
    return srv, p


def test_sample_weapon_picker_and_contract(browser: Any, sample_folder: Path, tmp_path: Path) -> None:
    srv, p = _page(browser, sample_folder)
    try:
        assert p.js(f"() => {V}.weapons()") == ["w0_90"]
        assert p.js(f"() => {V}.state()")["weapon"] is None          # the sample's table gives it none
        p.js(f"() => {{ {V}.play(0, {{blend: 0}}); {V}.pause(); {V}.seek(0); }}")
        bare = data_url_image(p.js(f"() => {V}.snapshot({{view: 'front', size: 256}})"))
        st = p.js(f"() => {V}.setWeapon('w0_90')")
        assert st["weapon"] == "w0_90"
        assert p.page.locator("#weapon").input_value() == "w0_90"
        armed = data_url_image(p.js(f"() => {V}.snapshot({{view: 'front', size: 256}})"))
        assert (np.abs(armed.astype(int) - bare.astype(int)).sum(axis=2) > 40).sum() > 30   # the sword shows
        p.page.screenshot(path=str(tmp_path / "viewer_weapon.png"))
        with pytest.raises(Exception, match="no weapon nope"):
            p.js(f"() => {V}.setWeapon('nope')")
        assert p.js(f"() => {V}.setWeapon(null)")["weapon"] is None
        again = data_url_image(p.js(f"() => {V}.snapshot({{view: 'front', size: 256}})"))
        assert (np.abs(again.astype(int) - bare.astype(int)).sum(axis=2) > 40).sum() < 10
        assert p.errors() == []
        assert any("/models/weapons/w0_90.glb" in r for r in p.requests)
    finally:
        p.close()
        srv.stop()


def test_real_character_holds_its_own_weapon_first(browser: Any, data_dir: Path) -> None:
    if not (data_dir / "weapons").is_dir():
        pytest.skip("no weapons/ in the data folder")
    srv, p = _page(browser, data_dir, 1)
    try:
        ws = p.js(f"() => {V}.weapons()")
        assert ws[0] == "w1_5" and len(ws) == 23
        assert p.js(f"() => {V}.state()")["weapon"] == "w1_5"
        assert p.js(f"() => {V}.setWeapon('w8_0l')")["weapon"] == "w8_0l"      # a pair: both hands
        hands = p.js("() => document.querySelector('#weapon').value")
        assert hands == "w8_0l" and p.errors() == []
    finally:
        p.close()
        srv.stop()


def test_a_scene_object_alone(browser: Any, data_dir: Path, tmp_path: Path) -> None:
    """`meteor-anim view BBox01.gmb`: the object on its own, no character needed."""
    src = data_dir / "objects"
    if not src.is_dir():
        pytest.skip("no objects/ in the data folder")
    srv = make_server(build_site(src, obj="bbox01"), "127.0.0.1", 0)
    srv.start()
    p = Page(browser, srv.url)
    try:
        p.page.wait_for_function("() => window.meteorViewer && window.meteorViewer.state().object", timeout=90000)
        st = p.js(f"() => {V}.state()")
        assert st["object"] == "BBox01" and st["character"] is None
        assert p.js(f"() => {V}.objects()") == ["BBox01", "bridge01", "Chair01", "Desk02"]
        img = data_url_image(p.js(f"() => {V}.snapshot({{view: 'front', size: 128}})"))
        assert (np.abs(img.astype(int) - [40, 44, 52]).sum(axis=2) > 30).mean() > 0.2   # the box fills the view
        assert p.js(f"() => {V}.showObject('Desk02')")["object"] == "Desk02"
        with pytest.raises(Exception, match="no object nope"):
            p.js(f"() => {V}.showObject('nope')")
        assert p.errors() == []
    finally:
        p.close()
        srv.stop()


def test_trail_and_hit_box_overlays(browser: Any, sample_folder: Path) -> None:
    srv, p = _page(browser, sample_folder)
    try:
        row = next(r for r in json.loads(srv_get(srv, "/api/p0.json"))["poses"] if r["id"] == 295)
        d = row["drags"][-1]
        p.js(f"() => {V}.setWeapon('w0_90')")
        p.js(f"() => {{ {V}.play(295, {{blend: 0}}); {V}.setSpeed(0.2); }}")
        p.page.wait_for_function(f"() => {V}.state().time > {d['start_time'] + 0.08}", timeout=30000)
        o = p.js(f"() => {V}.overlay({{hitBoxes: true}})")
        assert o["trail"] and o["trailVertices"] >= 4                # a ribbon of at least two points
        p.page.wait_for_function(f"() => {V}.state().time > {d['end_time'] + d['time'] + 0.05}", timeout=30000)
        assert p.js(f"() => {V}.overlay()")["trailVertices"] == 0     # every point has lived its Drag.time
        assert p.js(f"() => {V}.overlay({{trail: false}})")["trail"] is False
        assert p.errors() == []
    finally:
        p.close()
        srv.stop()


def srv_get(srv: Any, path: str) -> str:
    import urllib.request
    with urllib.request.urlopen(srv.url.rstrip("/") + path, timeout=30) as r:
        return r.read().decode("utf-8")
