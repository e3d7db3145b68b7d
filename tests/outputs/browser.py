"""Headless Chromium for the viewer tests: Debian's /usr/bin/chromium driven by Python
playwright (no browser download), software WebGL, no network beyond loopback."""
from __future__ import annotations

import base64
import io
import os
import shutil
from pathlib import Path
from typing import Any, Iterator, List, Tuple

import numpy as np
import pytest

CHROMIUM = os.environ.get("METEOR_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
        "--disable-quic", "--disable-default-apps", "--disable-extensions"]


def need_chromium() -> str:
    if not Path(CHROMIUM).exists():
        msg = f"{CHROMIUM} not installed (apt-get install chromium)"
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(msg + "; .ci/run installs it, so CI must have it")
        pytest.skip(msg)
    pytest.importorskip("playwright.sync_api", reason="playwright (the test extra) is not installed")
    return CHROMIUM


def launch() -> Iterator[Any]:
    """A Chromium browser for one test module."""
    exe = need_chromium()
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


class Page:
    """A page with its console and every request it made recorded."""

    def __init__(self, browser: Any, url: str, size: Tuple[int, int] = (1100, 760)) -> None:
        self.page = browser.new_page(viewport={"width": size[0], "height": size[1]})
        self.console: List[Tuple[str, str]] = []
        self.requests: List[str] = []
        self.page.on("console", lambda m: self.console.append((m.type, m.text)))
        self.page.on("pageerror", lambda e: self.console.append(("pageerror", str(e))))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(url)

    def ready(self, timeout: float = 90.0) -> None:
        self.page.wait_for_function("() => (window.meteorViewer && window.meteorViewer.state().pose !== null)"
                                    " || window.meteorViewerError", timeout=timeout * 1000)
        err = self.page.evaluate("() => window.meteorViewerError || null")
        assert err is None, err

    def js(self, expr: str, arg: Any = None) -> Any:
        """Evaluate a function expression (no eval: the page's CSP forbids it)."""
        return self.page.evaluate(expr, arg)

    def errors(self) -> List[Tuple[str, str]]:
        return [c for c in self.console if c[0] in ("error", "pageerror")]

    def close(self) -> None:
        self.page.close()


def data_url_image(url: str) -> np.ndarray:
    from PIL import Image
    head, _, data = url.partition(",")
    assert head == "data:image/png;base64", head[:40]
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))


def folder_with_17(synth_folder: Path, dst: Path) -> Path:
    """The synthetic game folder plus character 17: the real P0's files as rewritten by our
    writers for the synthetic folder, saved under P17's names (P0 has the "ALPHA" hair
    materials that drew wrongly as BLEND)."""
    shutil.copytree(synth_folder, dst)
    for f in list(dst.rglob("*")):
        low = f.name.lower()
        if f.is_file() and (low.startswith("p0.") or low.startswith("p0_")):
            shutil.copyfile(f, f.with_name(f.name[0] + "17" + f.name[2:]))
    return dst
