"""The viewer, third hardening pass (issue 27): cross-site requests do no work, failed
builds are cached with their error, a missing LOD is a 404, builds run one at a time
within the memory budget."""
from __future__ import annotations

import shutil
import threading
from pathlib import Path
from typing import Iterator

import pytest

from meteor_anim import _budget
from meteor_anim.outputs.viewer import build_site, make_server
from meteor_anim.outputs.viewer.models import Catalogue
from meteor_anim.outputs.viewer.server import ViewerServer

from .test_viewer import get, host


@pytest.fixture
def sample_server(sample_folder: Path) -> Iterator[ViewerServer]:
    srv = make_server(build_site(sample_folder, 0), "127.0.0.1", 0, timeout=2.0)
    srv.start()
    try:
        yield srv
    finally:
        srv.stop()


def _builds(srv: ViewerServer) -> int:
    cat = srv.resolve.__self__           # the Catalogue whose resolve the server calls
    return int(cat.builds)


@pytest.mark.parametrize("extra", [
    "Sec-Fetch-Site: cross-site\r\n",
    "Sec-Fetch-Site: same-site\r\n",             # another port on localhost is the same site
    "Origin: https://evil.example\r\n",
    "Origin: http://localhost:1\r\n",
    "Origin: null\r\n",
    "Sec-Fetch-Site: same-origin\r\nOrigin: http://evil.example\r\n",
])
def test_cross_site_requests_build_nothing(sample_server: ViewerServer, extra: str) -> None:
    """Any page the user had open could make the viewer build every model and LOD."""
    before = _builds(sample_server)
    for target in ("/models/p0.glb", "/api/p0.json", "/models/p0_full.glb"):
        code, _, body = get(sample_server, target, extra=extra)
        assert code == 403 and b"forbidden" in body, (target, code, body[:200])
    assert _builds(sample_server) == before


def test_own_page_and_plain_requests_still_work(sample_server: ViewerServer) -> None:
    before = _builds(sample_server)
    own = f"Sec-Fetch-Site: same-origin\r\nOrigin: http://{host(sample_server)}\r\n"
    assert get(sample_server, "/models/p0_full.glb", extra=own)[0] == 200
    assert get(sample_server, "/api/p0.json", extra="Sec-Fetch-Site: none\r\n")[0] == 200
    assert get(sample_server, "/models/p0.glb")[0] == 200                   # curl sends neither
    assert get(sample_server, "/", extra="Sec-Fetch-Site: cross-site\r\n")[0] == 200   # a link to the page
    assert _builds(sample_server) <= before + 2


def test_missing_lod_is_404(sample_server: ViewerServer) -> None:
    """Was a 500 (the build failed on the missing mesh)."""
    before = _builds(sample_server)
    for lod in ("800", "300"):
        assert get(sample_server, f"/models/p0_{lod}.glb")[0] == 404
    assert _builds(sample_server) == before


def test_failed_build_is_cached_with_its_error(sample_folder: Path, tmp_path: Path) -> None:
    """Each request rebuilt a model that could not be built."""
    game = tmp_path / "game"
    shutil.copytree(sample_folder, game)
    (game / "p0.amb").write_bytes(b"AMB\x00\x01junk")       # own frames broken: the build fails
    cat = Catalogue(game)
    errors = []
    for _ in range(3):
        with pytest.raises(Exception) as e:
            cat.glb(0)
        errors.append(str(e.value))
    assert cat.failed_builds == 1 and len(set(errors)) == 1 and "p0.amb" in errors[0]
    shutil.copyfile(sample_folder / "p0.amb", game / "p0.amb")         # fixed: the key changes, it builds
    assert cat.glb(0)[:4] == b"glTF" and cat.builds == 1


def test_builds_run_one_at_a_time(sample_folder: Path, monkeypatch) -> None:
    cat = Catalogue(sample_folder)
    real, running, most = cat._build, [0], [0]
    lock = threading.Lock()

    def counted(number, lod):
        with lock:
            running[0] += 1
            most[0] = max(most[0], running[0])
        try:
            return real(number, lod)
        finally:
            with lock:
                running[0] -= 1
    monkeypatch.setattr(cat, "_build", counted)
    threads = [threading.Thread(target=cat.resolve, args=(p,))
               for p in ("/models/p0.glb", "/models/p0_full.glb", "/api/p0.json") * 3]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert most[0] == 1 and cat.builds == 2          # the default LOD and "full": two models


def test_builds_respect_the_memory_budget(sample_folder: Path) -> None:
    cat = Catalogue(sample_folder)
    _budget.set_budget(_budget.MIN_BUDGET)
    try:
        import meteor_anim.outputs.viewer.models as models
        old = models.BUILD_BYTES_FACTOR
        models.BUILD_BYTES_FACTOR = 10_000
        try:
            with pytest.raises(_budget.BudgetError, match="character 0"):
                cat.glb(0)
        finally:
            models.BUILD_BYTES_FACTOR = old
    finally:
        _budget.set_budget(None)
    assert cat.builds == 0
