"""The viewer as an editor (``view --edit``): the server's edit requests (token, origin,
bounded bodies, refusals that write nothing), saves that change only the edited pose's bytes,
the chain preview through the action player, and the page driven in headless Chromium
(window.meteorViewer.edit, errors next to their field, undo/redo keys, dragging on the
timeline)."""
from __future__ import annotations

import json
import shutil
import socket
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any, Dict, Iterator, Optional, Tuple

import pytest

from meteor_anim.formats.pos import parse
from meteor_anim.model.folder import GameFolder
from meteor_anim.outputs.viewer import Site, ViewerServer, build_site, make_server

from ..conftest import real_file
from .browser import Page, launch

V = "window.meteorViewer"


@pytest.fixture()
def game(synth_folder: Path, tmp_path: Path) -> Path:
    """A writable copy of the synthetic game folder (real P0/P1 tables and frames, a
    synthetic character.amb, so every pose plays)."""
    return Path(shutil.copytree(synth_folder, tmp_path / "game"))


def _pos(folder: Path, n: int = 0) -> Path:
    p = GameFolder(folder).character(n).pos
    assert p is not None
    return Path(p)


@pytest.fixture()
def served(game: Path) -> Iterator[Tuple[Site, ViewerServer]]:
    site = build_site(game, 0, edit=True)
    srv = make_server(site, "127.0.0.1", 0)
    srv.start()
    try:
        yield site, srv
    finally:
        srv.stop()


def _post(srv: ViewerServer, path: str, body: Any, token: Optional[str], headers: Optional[Dict[str, str]] = None,
          raw: Optional[bytes] = None) -> Tuple[int, Any]:
    h = {"Content-Type": "application/json"}
    if token is not None:
        h["X-Meteor-Token"] = token
    h.update(headers or {})
    data = raw if raw is not None else json.dumps(body).encode()
    req = urllib.request.Request(srv.url.rstrip("/") + path, data=data, headers=h, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode("utf-8", "replace")


def test_edit_requests_need_the_token_and_the_viewers_own_page(served) -> None:
    site, srv = served
    tok = site.editor.token
    ok = {"pose": 295}
    assert _post(srv, "/api/edit/p0/pose", ok, tok)[0] == 200
    assert _post(srv, "/api/edit/p0/pose", ok, None)[0] == 403
    assert _post(srv, "/api/edit/p0/pose", ok, "guess")[0] == 403
    code, text = _post(srv, "/api/edit/p0/set", {"pose": 295, "patch": {"link": 296}}, tok,
                       {"Origin": "http://evil.example"})
    assert code == 403 and "own page" in text
    assert _post(srv, "/api/edit/p0/save", {}, tok, {"Sec-Fetch-Site": "cross-site"})[0] == 403
    assert _post(srv, "/api/edit/p0/pose", ok, tok, {"Origin": srv.url.rstrip("/")})[0] == 200
    assert _post(srv, "/api/edit/p0/pose", None, tok, raw=b"x" * (70 * 1024))[0] == 413
    assert _post(srv, "/api/edit/p0/nothing", ok, tok)[0] == 404
    # a foreign page cannot make the server build a model either
    req = urllib.request.Request(srv.url + "models/p0.glb", headers={"Sec-Fetch-Site": "cross-site"})
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(req, timeout=30)
    assert e.value.code == 403
    # nothing of that wrote anything
    assert not site.editor.session(0).unsaved()


def test_a_read_only_viewer_takes_no_post(game: Path) -> None:
    site = build_site(game, 0)
    srv = make_server(site, "127.0.0.1", 0)
    srv.start()
    try:
        assert _post(srv, "/api/edit/p0/pose", {"pose": 1}, "x")[0] == 405
        listing = json.loads(urllib.request.urlopen(srv.url + "api/characters.json", timeout=30).read())
        assert listing["edit"] is None
    finally:
        srv.stop()


def test_edits_saved_change_only_that_pose_and_keep_a_backup(served, game: Path) -> None:
    site, srv = served
    tok = site.editor.token
    path = _pos(game)
    before = path.read_bytes()
    code, r = _post(srv, "/api/edit/p0/pose", {"pose": 295}, tok)
    table, opens = r["pose"]["table"], r["pose"]["windows"]["next_pose"][0]
    nxt = dict(table["next_poses"][-1], start=table["next_poses"][-1]["start"] - 3)
    attacks = table["attacks"] + [{"start": table["end"] - 6, "end": table["end"] - 4, "bones": ["bau_L_Hand"]}]
    code, r = _post(srv, "/api/edit/p0/set", {"pose": 295, "patch": {"next_poses": [nxt], "attacks": attacks,
                                                                     "link": 297}}, tok)
    assert code == 200 and "error" not in r, r
    assert r["state"]["unsaved"] == [295] and r["state"]["dirty"]
    assert r["pose"]["windows"]["next_pose"][0] < opens       # the window opens earlier on the clock
    assert r["row"]["next_poses"][-1]["start"] == nxt["start"]
    # refused: nothing changes, the field is named
    code, bad = _post(srv, "/api/edit/p0/set", {"pose": 295, "patch": {"link": 99999}}, tok)
    assert code == 200 and bad["field"] == "link" and "names no pose" in bad["error"]
    code, saved = _post(srv, "/api/edit/p0/save", {}, tok)
    assert saved["poses_changed"] == [295] and saved["state"]["dirty"] is False
    assert Path(saved["backup"]).read_bytes() == before and Path(saved["backup"]).parent == path.parent
    after = path.read_bytes()
    a, b = parse(before), parse(after)
    assert [p.id for p in a.poses if p != b.get(p.id)] == [295]
    for p in a.poses:
        if p.id != 295:
            assert p._raw == b.get(p.id)._raw
    q = b.get(295)
    assert q.link == 297 and q.next_poses[-1].start == nxt["start"] and len(q.attacks) == len(attacks)
    assert q.attacks[-1].bones == ["bau_L_Hand"] and q.attacks[-1].bones_raw == ["bau L Hand"]
    # the file changed behind the editor's back: the next save is refused, nothing written
    _post(srv, "/api/edit/p0/set", {"pose": 295, "patch": {"link": 298}}, tok)
    path.write_bytes(after + b"\n")
    code, r = _post(srv, "/api/edit/p0/save", {}, tok)
    assert r["conflict"] is True and "changed on disk" in r["error"]
    assert path.read_bytes() == after + b"\n"


def test_undo_and_redo_restore_the_files_own_bytes(served, game: Path) -> None:
    site, srv = served
    tok = site.editor.token
    path = _pos(game)
    before = path.read_bytes()
    _post(srv, "/api/edit/p0/set", {"pose": 20, "patch": {"link": 21}}, tok)
    _post(srv, "/api/edit/p0/set", {"pose": 21, "patch": {"link": 0}}, tok)
    code, r = _post(srv, "/api/edit/p0/undo", {}, tok)
    assert r["pose"]["id"] == 21 and r["state"]["redo"] == 1
    code, r = _post(srv, "/api/edit/p0/undo", {}, tok)
    assert r["state"]["dirty"] is False and r["state"]["undo"] == 0
    code, r = _post(srv, "/api/edit/p0/undo", {}, tok)
    assert r["error"] == "nothing to undo"
    code, r = _post(srv, "/api/edit/p0/save", {}, tok)
    assert r["written"] and r["poses_changed"] == [] and r["backup"] is None
    assert path.read_bytes() == before
    code, r = _post(srv, "/api/edit/p0/redo", {}, tok)
    assert r["pose"]["id"] == 20 and r["pose"]["table"]["link"] == 21


def test_a_chain_plays_the_queued_move_through_the_action_player(served) -> None:
    site, srv = served
    tok = site.editor.token
    p = parse(real_file("P0.pos").read_bytes()).get(295)
    code, r = _post(srv, "/api/edit/p0/chain", {"pose": 295, "next": 296}, tok)
    assert code == 200 and r["queued"] is True, r
    starts = [e for e in r["events"] if e["type"] == "pose_started"]
    assert [e["pose"] for e in starts][:2] == [295, 296]
    # 296 starts inside 295's NextPose window or at its end, after the input at r["at"]
    assert starts[1]["t"] >= r["at"] and starts[1]["blend"] == pytest.approx(p.next_poses[-1].time)
    # the chain plays the edited table: a longer NextPose blend time is the blend into 296
    win = {"start": p.next_poses[-1].start, "end": p.next_poses[-1].end, "time": 0.4}
    code, e = _post(srv, "/api/edit/p0/set", {"pose": 295, "patch": {"next_poses": [win]}}, tok)
    code, r1 = _post(srv, "/api/edit/p0/chain", {"pose": 295, "next": 296}, tok)
    again = [e for e in r1["events"] if e["type"] == "pose_started"]
    assert again[1]["pose"] == 296 and again[1]["blend"] == pytest.approx(0.4)
    code, bad = _post(srv, "/api/edit/p0/chain", {"pose": 295, "next": 296, "dt": 0}, tok)
    assert bad["field"] == "dt"


def test_the_edited_pose_alone_as_a_glb(served) -> None:
    site, srv = served
    tok = site.editor.token
    _post(srv, "/api/edit/p0/set", {"pose": 0, "patch": {"segments": [{"kind": "action", "start": 1, "end": 65,
                                                                        "speed": 2}]}}, tok)
    from pygltflib import GLTF2
    data = urllib.request.urlopen(srv.url + "api/edit/p0/pose/0.glb", timeout=60).read()
    g = GLTF2.load_from_bytes(data)
    assert len(g.animations) == 1 and not g.meshes
    acc = g.accessors[g.animations[0].samplers[0].input]
    assert acc.max[0] == pytest.approx(64 / 30 / 2, abs=1e-5)       # the new clock: twice as fast
    with pytest.raises(urllib.error.HTTPError):
        urllib.request.urlopen(srv.url + "api/edit/p0/pose/99999.glb", timeout=30)


# ---- the page --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    yield from launch()


def test_the_page_edits_saves_and_shows_refusals_next_to_the_field(browser: Any, served, game: Path) -> None:
    site, srv = served
    path = _pos(game)
    before = path.read_bytes()
    p = Page(browser, srv.url, size=(1300, 900))
    try:
        p.ready()
        assert p.js(f"() => {V}.state().dirty") is False
        t = p.js(f"async () => {V}.edit.pose(295)")
        assert t["id"] == 295 and "table" in t and t["key_times"][0] == 0
        p.js(f"() => {V}.play(295, {{blend: 0}})")
        opened = p.js(f"async () => {V}.edit.open(295)")
        nxt = opened["table"]["next_poses"][-1]
        # a moved NextPose window, typed in the form
        field = p.page.locator('#edit-form input[data-field="next_poses[0].start"]')
        field.fill(str(nxt["start"] - 2))
        field.dispatch_event("change")
        p.page.wait_for_function(f"() => {V}.state().dirty === true")
        assert "unsaved: pose 295" in p.page.locator("#edit-dirty").inner_text()
        # a refused value: shown next to its field, nothing changed
        r = p.js(f"async () => {V}.edit.set(295, {{loop_start: 1, loop_end: 99999}})")
        assert r["field"] == "loop_start"
        assert "inside the pose" in p.page.locator('#editor .err[data-for="loop_start"]').inner_text()
        # a new attack window and a changed link, through the API
        tb = p.js(f"async () => {V}.edit.pose(295)")["table"]
        att = tb["attacks"] + [{"start": tb["end"] - 5, "end": tb["end"] - 3, "bones": ["weapon"]}]
        res = p.js(f"async () => {V}.edit.set(295, {{attacks: {json.dumps(att)}, link: 297}})")
        assert "link" in res["changed"]
        # the timeline shows the new attack as an editable span at once
        assert p.page.locator('#tracks .span.edit[data-list="attacks"]').count() == len(att)
        # undo and redo from the keyboard
        p.page.locator("#stage canvas").click()
        p.page.keyboard.press("Control+z")
        p.page.wait_for_function(f"() => {V}.edit.state().redo === 1")
        assert p.js(f"async () => {V}.edit.pose(295)")["table"]["link"] is None
        p.page.keyboard.press("Control+Shift+z")
        p.page.wait_for_function(f"() => {V}.edit.state().redo === 0")
        assert p.js(f"async () => {V}.edit.pose(295)")["table"]["link"] == 297
        saved = p.js(f"async () => {V}.edit.save()")
        assert saved["poses_changed"] == [295] and Path(saved["backup"]).read_bytes() == before
        assert p.js(f"() => {V}.state().dirty") is False
        assert p.errors() == []
    finally:
        p.close()
    a, b = parse(before), parse(path.read_bytes())
    assert [q.id for q in a.poses if q._raw != b.get(q.id)._raw] == [295]
    q = b.get(295)
    assert (q.link, q.next_poses[-1].start, len(q.attacks)) == (297, nxt["start"] - 2, len(att))


def test_a_faster_segment_plays_at_once_and_a_drag_on_the_timeline_moves_a_window(browser: Any, served) -> None:
    site, srv = served
    p = Page(browser, srv.url, size=(1300, 900))
    try:
        p.ready()
        p.js(f"() => {V}.play(0, {{blend: 0}})")
        p.js(f"async () => {V}.edit.open(0)")
        old = next(q for q in p.js(f"() => {V}.poses()") if q["id"] == 0)["duration"]
        p.js(f"async () => {V}.edit.set(0, {{segments: [{{kind: 'action', start: 1, end: 65, speed: 2}}]}})")
        new = next(q for q in p.js(f"() => {V}.poses()") if q["id"] == 0)["duration"]
        assert new == pytest.approx(old / 2, abs=1e-5)
        p.page.wait_for_timeout(300)
        st = p.js(f"() => {V}.state()")
        assert st["pose"] == 0 and st["time"] <= new + 1e-6
        # drag the loop span's right edge to the left: the loop ends earlier
        span = p.page.locator('#tracks .span.edit[data-list="pose"]')
        box = span.bounding_box()
        p.page.mouse.move(box["x"] + box["width"] - 2, box["y"] + box["height"] / 2)
        p.page.mouse.down()
        p.page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] / 2, steps=5)
        p.page.mouse.up()
        p.page.wait_for_function(f"() => {V}.edit.state().undo >= 2")
        t = p.js(f"async () => {V}.edit.pose(0)")["table"]
        assert t["loop_start"] == 1 and 25 <= t["loop_end"] <= 40
        chain = p.js(f"async () => {V}.edit.chain(295, 296)")
        assert chain["queued"] is True and p.js(f"() => {V}.edit.state().chaining") is True
        assert p.errors() == []
    finally:
        p.close()
