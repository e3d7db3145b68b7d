"""``meteor-anim export``: glTF / GLB / BVH files for one character or a whole game folder."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Dict, List

from ..model.folder import GameFolder
from ..outputs.options import FORMATS, ROOT_MOTION_MODES, ExportOptions
from ._table import emit
from .args import add_alpha, add_character, add_lod, add_poses, add_weapon, at_least_one, excludes, needs, positive
from .progress import bar, step_bar


def register(sub: Any) -> None:
    p = sub.add_parser(
        "export", help="write glTF/GLB or BVH files of one character or every character",
        description="Export character N (or --all) of a game folder: skinned mesh, skeleton with dummies and "
                    "one animation per pose on the game's timing (glTF/GLB), or the skeleton and the poses "
                    "at 30 fps (BVH). Files are OUT/p{N}.glb, .gltf or .bvh (+ .bvh.json); with --separate "
                    "OUT/p{N}.gltf + p{N}.bin + PNG textures, with --split OUT/p{N}-pose{ID}.bvh (+ .bvh.json) "
                    "per pose.",
        epilog="Conventions (axes, scale, root motion, extras) are in docs/export.md.")
    p.add_argument("folder", type=Path, help="game folder (searched recursively)")
    who = p.add_mutually_exclusive_group(required=True)
    add_character(who, required=False)
    who.add_argument("--all", action="store_true", help="every character of the folder, in parallel")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="OUT", help="output folder (created if needed)")
    p.add_argument("--format", choices=tuple(FORMATS), default="glb", help="file format (default glb)")
    add_lod(p)
    add_poses(p)
    p.add_argument("--root-motion", choices=ROOT_MOTION_MODES, default="keep",
                   help="d_base motion: keep = as in the frames, bake = onto the body with the root held "
                        "at rest, drop = discard (default keep)")
    p.add_argument("--scale", type=positive, default=None, metavar="S",
                   help="metres per game unit (default: meteor_anim.spaces.DEFAULT_GLTF_SCALE)")
    add_alpha(p, help="\"ALPHA\" materials: mask = alpha test at 0.5 (default; their alpha is 0 or 255), "
                      "blend = glTF BLEND")
    add_weapon(p)
    p.add_argument("--jobs", type=at_least_one, default=None, metavar="J", help="worker processes for --all "
                   "(default min(cpu, 4))")
    p.add_argument("--separate", action="store_true",
                   help="with --format gltf: the buffer in p{N}.bin and every texture as a PNG beside the .gltf "
                        "(for editing), instead of base64 inside it")
    p.add_argument("--split", action="store_true",
                   help="with --format bvh: one p{N}-pose{ID}.bvh (+ .bvh.json) per pose instead of one file")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--skip-existing", action="store_true",
                   help="keep outputs that exist and are complete (listed in the summary) and write the rest: "
                        "an interrupted --all resumes")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no warnings on stderr")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run_export, rules=[needs("--jobs", "--all"), excludes("--skip-existing", "--force"),
                                            needs("--separate", "--format=gltf"), needs("--split", "--format=bvh")])


def _size(n: int) -> str:
    return f"{n / 1e6:.1f} MB" if n >= 100_000 else f"{n / 1e3:.1f} kB"


def _names(paths: List[str], most: int = 4) -> str:
    """File names, the first ``most`` of them (a split BVH has hundreds)."""
    names = [Path(p).name for p in paths]
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def run_export(args: argparse.Namespace) -> int:
    # lazy: the writers (pygltflib) would add ~0.3 s to every meteor-anim start
    from ..outputs.batch import export_character, export_folder
    opts = ExportOptions(format=args.format, lod=args.lod, poses=args.poses, root_motion=args.root_motion,
                         scale=args.scale, force=args.force, alpha=args.alpha, skip_existing=args.skip_existing,
                         separate=args.separate, split=args.split, weapon=args.weapon)
    if args.all:
        folder = GameFolder(args.folder)   # scanned once: the workers get this index
        n_chars = len(folder.characters)
        bars: List[Any] = []

        def tick(r: Any) -> None:
            # made on the first result, after the pool has started its workers
            if not bars:
                bars.append(bar(n_chars, "char", args.quiet, "export"))
            if bars[0] is not None:
                bars[0].update(1)
                bars[0].set_postfix_str(f"p{r.number} {'skipped' if r.skipped else 'ok' if r.ok else 'FAILED'}")
        try:
            batch = export_folder(folder, args.out, opts, jobs=args.jobs, progress=tick)
        finally:
            if bars and bars[0] is not None:
                bars[0].close()
        results = batch.results
        summary: Dict[str, Any] = batch.to_dict()
    else:
        step, close = step_bar("pose", args.quiet, f"p{args.character}")
        try:
            r = export_character(args.folder, args.character, args.out, opts, progress=step)
        finally:
            close()
        results = [r]
        summary = {"ok": True, "seconds": round(r.seconds, 3), "exported": [] if r.skipped else [r.number],
                   "skipped": [r.number] if r.skipped else [], "failed": [], "results": [r.to_dict()]}
    if not args.quiet and not args.json:
        for r in results:
            for w in r.warnings:
                print(f"meteor-anim: warning: {w}", file=sys.stderr)
    lines = []
    for r in results:
        if r.skipped:
            verb = "exists and is" if len(r.kept) == 1 else "exist and are"
            lines.append(f"p{r.number}: skipped: {_names(r.kept)} {verb} complete (--skip-existing)")
        elif r.ok:
            if r.kept:
                lines.append(f"p{r.number}: kept {_names(r.kept)} (complete; --skip-existing)")
            lines.append(f"p{r.number}: {_names(r.paths)}  {r.animations} animations  "
                         f"{_size(r.bytes)}  {r.seconds:.2f} s")
        else:
            lines.append(f"p{r.number}: FAILED: {r.error}")
    failed = [r for r in results if not r.ok]
    skipped = [r for r in results if r.skipped]
    lines.append(f"{len(results) - len(failed) - len(skipped)} exported, "
                 + (f"{len(skipped)} skipped ({', '.join(f'p{r.number}' for r in skipped)}), " if skipped else "")
                 + f"{len(failed)} failed"
                 + (f" ({', '.join(f'p{r.number}' for r in failed)})" if failed else "")
                 + f" -> {args.out}")
    emit(summary, args.json, "\n".join(lines))
    if failed:
        print("meteor-anim: error: export failed for " + "; ".join(f"p{r.number}: {r.error}" for r in failed),
              file=sys.stderr)
        return 1
    return 0
