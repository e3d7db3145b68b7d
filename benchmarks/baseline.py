"""A pinned earlier revision of the project, as a benchmark's baseline (``--baseline REV``).

Instead of kept copies of superseded code, a benchmark names the revision whose code it
measures against: :func:`tree` extracts that revision's ``meteor_anim/`` and ``fuzz/``
(``git archive``, no work tree, no install) once into a scratch folder
(``$METEOR_BASELINE_CACHE``, default ``~/.cache/meteor-anim/baseline/<commit>``, kept so numba's
cache of its kernels survives between runs), and :func:`run` times code there in a child
process that imports the package from that folder only, under the same interpreter and
dependencies.  The child reads its arguments as JSON on stdin and prints one JSON line.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any, Dict, Optional

ROOT = Path(__file__).resolve().parents[1]

#: what the child runs first: the pinned tree ahead of everything, then the caller's code
_PRELUDE = """
import json, sys
sys.path.insert(0, {tree!r})
import meteor_anim
assert meteor_anim.__file__.startswith({tree!r}), meteor_anim.__file__
ARGS = json.loads(sys.stdin.read())
def emit(obj):
    print(json.dumps(obj), flush=True)
"""


def commit(rev: str) -> str:
    """The full commit id of ``rev`` (a name, a short id, ``main~3``)."""
    try:
        out = subprocess.run(["git", "rev-parse", "--verify", f"{rev}^{{commit}}"], cwd=ROOT, check=True,
                             capture_output=True, text=True)
    except (subprocess.CalledProcessError, FileNotFoundError) as e:
        raise SystemExit(f"--baseline {rev}: not a revision of this repository ({e})") from None
    return out.stdout.strip()


def cache_dir() -> Path:
    return Path(os.environ.get("METEOR_BASELINE_CACHE", Path.home() / ".cache" / "meteor-anim" / "baseline"))


def tree(rev: str) -> Path:
    """The folder holding revision ``rev``'s package (extracted on first use)."""
    sha = commit(rev)
    dest = cache_dir() / sha
    if (dest / "meteor_anim" / "__init__.py").is_file():
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{sha[:10]}-", dir=dest.parent))
    paths = [p for p in ("meteor_anim", "fuzz") if subprocess.run(
        ["git", "cat-file", "-e", f"{sha}:{p}"], cwd=ROOT, capture_output=True).returncode == 0]
    archive = subprocess.run(["git", "archive", sha, *paths], cwd=ROOT, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive, check=True)
    try:
        tmp.rename(dest)
    except OSError:              # another run extracted it meanwhile
        shutil.rmtree(tmp, ignore_errors=True)
    return dest


def run(rev: str, code: str, args: Optional[Dict[str, Any]] = None, timeout: float = 1800) -> Dict[str, Any]:
    """Run ``code`` in a child whose ``meteor_anim`` is revision ``rev``'s; ``ARGS`` holds
    ``args``, ``emit(obj)`` returns a result.  The last JSON line the child prints."""
    where = tree(rev)
    env = dict(os.environ, PYTHONPATH=str(where))
    p = subprocess.run([sys.executable, "-c", _PRELUDE.format(tree=str(where)) + code], cwd=where, env=env,
                       input=json.dumps(args or {}), capture_output=True, text=True, timeout=timeout)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        raise RuntimeError(f"baseline {rev} failed (exit {p.returncode}):\n{p.stderr[-3000:]}")
    result: Dict[str, Any] = json.loads(lines[-1])
    return result


#: the oracle child: ``call`` (defined by the caller's code) answers length-prefixed requests
_SERVE = """
import pickle, struct, sys
sys.path.insert(0, {tree!r})
import meteor_anim
assert meteor_anim.__file__.startswith({tree!r}), meteor_anim.__file__
{code}
inp, out = sys.stdin.buffer, sys.stdout.buffer
while True:
    head = inp.read(4)
    if len(head) < 4:
        break
    args = pickle.loads(inp.read(struct.unpack("<I", head)[0]))
    try:
        res = ("ok", call(*args))
    except Exception as e:
        res = ("raised", type(e).__name__, str(e), getattr(e, "line", None), getattr(e, "offset", None))
    try:
        blob = pickle.dumps(res)
    except Exception as e:
        blob = pickle.dumps(("unpicklable", repr(e)))
    out.write(struct.pack("<I", len(blob)) + blob)
    out.flush()
"""


class Oracle:
    """A child process running revision ``rev``'s code, asked one call at a time: how the
    tests compare a reader with the one it replaced, without a copy of the old reader.

    ``code`` defines ``call(*args)``; ``oracle(*args)`` returns ``("ok", result)`` (the result
    pickled across, so its classes are looked up by name in this process: today's classes
    holding the old reader's values) or ``("raised", type name, message, line, offset)``."""

    def __init__(self, rev: str, code: str) -> None:
        where = tree(rev)
        self.rev = rev
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVE.format(tree=str(where), code=code)], cwd=where,
                                     env=dict(os.environ, PYTHONPATH=str(where)), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE)

    def __call__(self, *args: Any) -> Any:
        import pickle
        import struct
        assert self.proc.stdin is not None and self.proc.stdout is not None
        blob = pickle.dumps(args)
        self.proc.stdin.write(struct.pack("<I", len(blob)) + blob)
        self.proc.stdin.flush()
        head = self.proc.stdout.read(4)
        if len(head) < 4:
            raise RuntimeError(f"the baseline {self.rev} child died (exit {self.proc.wait()})")
        return pickle.loads(self.proc.stdout.read(struct.unpack("<I", head)[0]))

    def close(self) -> None:
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            self.proc.wait(timeout=30)


def available(rev: str) -> Optional[str]:
    """None when revision ``rev`` can be used here, else why not (a shallow clone, no git)."""
    try:
        commit(rev)
    except SystemExit as e:
        return str(e)
    return None
