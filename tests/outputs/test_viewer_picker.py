"""The viewer's character picker and pose list on the real folder, which lacks
character.amb (issue 26): a short picker label with the full phrase beside it, and a
"playable only" filter on by default (P0 has 574 poses, most of which cannot play)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterator

import pytest

from meteor_anim.outputs.viewer import build_site, make_server

from .browser import Page, launch


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    yield from launch()


@pytest.fixture(scope="module")
def page(browser: Any, data_dir: Path) -> Iterator[Page]:
    srv = make_server(build_site(data_dir, 0), "127.0.0.1", 0)
    srv.start()
    p = Page(browser, srv.url)
    try:
        p.ready()
        yield p
    finally:
        p.close()
        srv.stop()


def test_picker_label_is_short_and_the_note_says_it_all(page: Page) -> None:
    pg = page.page
    label = pg.locator('#character option[value="0"]').inner_text()
    assert label == "p0 (no character.amb)"
    assert "shared frames" in (pg.locator('#character option[value="0"]').get_attribute("title") or "")
    note = pg.locator("#charnote")
    assert note.is_visible() and "character.amb (shared frames, source 0)" in note.inner_text()
    assert page.errors() == []


def test_playable_only_filter(page: Page) -> None:
    pg = page.page
    poses = page.js("() => window.meteorViewer.poses()")
    n_play = sum(p["playable"] for p in poses)
    assert 0 < n_play < len(poses) == 574
    box = pg.locator("#playableonly")
    assert box.is_checked()                                   # on by default
    visible = pg.locator("#poses .pose:visible")
    assert visible.count() == n_play and pg.locator("#poses .pose.off:visible").count() == 0
    assert pg.locator("#posecount").inner_text() == f"{n_play} shown · {n_play} of 574 playable"
    box.uncheck()
    assert pg.locator("#poses .pose:visible").count() == 574
    why = pg.locator('#poses .pose.off .why').first.inner_text()
    assert why == "not playable: needs character.amb, not found"      # the reason `poses` prints
    box.check()
    pg.fill("#search", "140")
    assert all("140" in t for t in pg.locator("#poses .pose:visible").all_inner_texts())
    pg.fill("#search", "")
    assert page.errors() == []
