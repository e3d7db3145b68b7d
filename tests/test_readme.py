"""The README starts a newcomer: a GIF of the sample character at the top and the two
commands for a fresh machine, the second being the one CI runs."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")

INSTALL_AND_DEMO = "python -m pip install . && meteor-anim demo"
INSTALL_AND_TEST = "python -m pip install -e '.[test]' && python -m pytest -q"


def test_the_top_image_is_an_animated_gif_of_the_sample():
    first = re.search(r'<img src="([^"]+)"|!\[[^\]]*\]\(([^)]+)\)', README)
    assert first is not None and README.index(first.group(0)) < README.index("## ")
    path = ROOT / (first.group(1) or first.group(2))
    from PIL import Image
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames > 1
    assert "sample" in path.name           # rendered from the generated sample (tools/readme_gif.py)


def test_the_two_fresh_machine_commands():
    block = README[README.index("## Try it on a fresh machine"):]
    block = block[:block.index("\n## ", 3)]
    lines = [ln.strip() for ln in re.search(r"```bash\n(.*?)```", block, re.S).group(1).splitlines() if ln.strip()]
    assert lines == [INSTALL_AND_DEMO, INSTALL_AND_TEST]
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "python -m pip install -q -e '.[test]'" in ci and "\npython -m pytest -q\n" in ci
    assert "skip" in block                 # says that tests needing game files skip without them


def test_every_command_has_an_example():
    from meteor_anim.cli.registry import build_parser as _parser
    sub = next(a for a in _parser()._actions if a.dest == "command")
    for name in sub.choices:
        assert f"meteor-anim {name} " in README, name
