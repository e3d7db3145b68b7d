"""The ``.amb`` animation frames (binary, little-endian, ``BANIM`` magic).

Layout::

    offset  size  field
    0       5     magic  b"BANIM"
    5       4     int32  bones    B
    9       4     int32  dummies  D
    13      4     int32  frames   F
    17      4     int32  fps
    21      F*R   F records of R = 20 + 16*B + 33*D bytes each:
                    int32 flag, int32 frame number, float32[3] root-bone local position,
                    B x float32[4] bone local rotation (w x y z),
                    D x (5-byte NUL-padded parent tag, float32[3] position, float32[4] rotation)

The records are read with one ``np.frombuffer`` call on a packed structured dtype that
matches the record byte for byte (:func:`record_dtype`); nothing is converted or copied,
and :func:`serialize` writes the same bytes back.  The file must end exactly after the
last record: trailing bytes are an error (the game never writes any, and a size mismatch
is the only sign of a wrong header or a truncated copy).
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Optional, Tuple, Union, overload

import numpy as np

from ._text import MAX_ABS_FLOAT
from ..errors import FormatError, MeteorError, PathArg, read_error, excerpt

__all__ = ["AmbFile", "FILE_TYPE", "parse", "serialize", "open_mmap", "record_dtype",
           "record_size", "FrameNotFoundError", "MAGIC", "HEADER_SIZE",
           "MAX_BONES", "MAX_DUMMIES", "MAX_FPS", "MAX_ABS_FLOAT", "check_values"]

MAGIC = b"BANIM"
HEADER_SIZE = 21
_HEADER = struct.Struct("<5s4i")
#: Limits the reader enforces before touching the records (the game's files: 30, 6, 30).
MAX_BONES = 1024
MAX_DUMMIES = 1024
MAX_FPS = 1000
#: Longest dummy parent tag (5 bytes; the game's are at most 4 plus a NUL).
TAG_BYTES = 5


class FrameNotFoundError(MeteorError, KeyError):
    """A frame number that no record of the file carries."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


def record_size(bones: int, dummies: int) -> int:
    """Bytes per frame record: 20 + 16*bones + 33*dummies (698 for the game's 30/6)."""
    return 20 + 16 * bones + 33 * dummies


@lru_cache(maxsize=64)
def record_dtype(bones: int, dummies: int) -> np.dtype:
    """The packed little-endian structured dtype of one record; ``itemsize == record_size``."""
    dummy = np.dtype([("parent", f"S{TAG_BYTES}"), ("position", "<f4", (3,)),
                      ("rotation", "<f4", (4,))])
    dt = np.dtype([("flag", "<i4"), ("frame", "<i4"), ("root_position", "<f4", (3,)),
                   ("rotations", "<f4", (bones, 4)), ("dummies", dummy, (dummies,))])
    assert dt.itemsize == record_size(bones, dummies)
    return dt


@dataclass(eq=False)
class AmbFile:
    """A parsed ``.amb``: the header counts and the records as one structured array.

    The array properties are views into :attr:`records` (no copies).  Parsed files and
    :meth:`from_arrays` results are read-only; build a new file to change frames.
    """

    num_bones: int
    num_dummies: int
    fps: int
    #: (F,) structured array with dtype :func:`record_dtype` ``(num_bones, num_dummies)``.
    records: np.ndarray
    #: The file the records came from (None when built in memory), so that code using the
    #: values far from the reader can still name the file in its errors.
    path: Optional[str] = None

    def __post_init__(self) -> None:
        self.num_bones = int(self.num_bones)
        self.num_dummies = int(self.num_dummies)
        self.fps = int(self.fps)
        self.path = None if self.path is None else str(self.path)
        _check_counts(self.num_bones, self.num_dummies, self.fps, ValueError)
        want = record_dtype(self.num_bones, self.num_dummies)
        if self.records.dtype != want or self.records.ndim != 1:
            raise ValueError(f"records must be a 1-d array of record_dtype({self.num_bones}, "
                             f"{self.num_dummies}), got {self.records.dtype} with shape {self.records.shape}")

    def __repr__(self) -> str:  # the records would print thousands of numbers
        span = "" if not self.num_frames else f", numbers {self.first_frame}..{self.last_frame}"
        return (f"AmbFile(num_bones={self.num_bones}, num_dummies={self.num_dummies}, fps={self.fps}, "
                f"{self.num_frames} frames{span})")

    # views --------------------------------------------------------------------------
    @property
    def flags(self) -> np.ndarray:
        """(F,) int32 per-record flag (-1 in every game file seen)."""
        return self.records["flag"]

    @property
    def frame_numbers(self) -> np.ndarray:
        """(F,) int32 frame number of each record (from 0 in a character's own file, 1 in character.amb)."""
        return self.records["frame"]

    @property
    def root_positions(self) -> np.ndarray:
        """(F, 3) float32 local position of the root bone (bone 0)."""
        return self.records["root_position"]

    @property
    def rotations(self) -> np.ndarray:
        """(F, B, 4) float32 local rotation ``w x y z`` of every bone."""
        return self.records["rotations"]

    @property
    def dummy_parents(self) -> np.ndarray:
        """(F, D) ``S5`` parent tags (``b"NULL"``, ``b"b13"``, ...; trailing NULs dropped by numpy)."""
        return self.records["dummies"]["parent"]

    @property
    def dummy_positions(self) -> np.ndarray:
        """(F, D, 3) float32 local position of every dummy."""
        return self.records["dummies"]["position"]

    @property
    def dummy_rotations(self) -> np.ndarray:
        """(F, D, 4) float32 local rotation ``w x y z`` of every dummy."""
        return self.records["dummies"]["rotation"]

    @property
    def num_frames(self) -> int:
        return int(self.records.shape[0])

    @property
    def first_frame(self) -> Optional[int]:
        """Frame number of the first record (None for a file without frames)."""
        return int(self.records["frame"][0]) if len(self.records) else None

    @property
    def last_frame(self) -> Optional[int]:
        """Frame number of the last record (None for a file without frames)."""
        return int(self.records["frame"][-1]) if len(self.records) else None

    @property
    def record_size(self) -> int:
        return record_size(self.num_bones, self.num_dummies)

    # lookup -------------------------------------------------------------------------
    @overload
    def frame_indices(self, frame_numbers: int) -> int: ...
    @overload
    def frame_indices(self, frame_numbers: np.ndarray) -> np.ndarray: ...
    @overload
    def frame_indices(self, frame_numbers: Union[np.ndarray, int]) -> Union[np.ndarray, int]: ...

    def frame_indices(self, frame_numbers: Union[np.ndarray, int]) -> Union[np.ndarray, int]:
        """Record index of each frame number (an int for an int, an int64 array for an array).

        Game files number their records consecutively, so the index is ``n - first``
        checked against the record; other files fall back to a sorted search.  When a
        number occurs more than once the first record carrying it is returned.  Raises
        :class:`FrameNotFoundError` naming the missing numbers.
        """
        fn = self.records["frame"]
        scalar = np.ndim(frame_numbers) == 0
        want = np.asarray(frame_numbers)
        if want.dtype.kind not in "iu":
            # whole-valued floats (e.g. an empty np.array([])) are accepted; anything else is a bug
            if not (want.dtype.kind == "f" and np.all(np.mod(want, 1) == 0)):
                raise TypeError(f"frame numbers must be integers, got {want.dtype}")
        want = want.astype(np.int64, copy=False)
        f = len(fn)
        if f == 0:
            if want.size:
                raise FrameNotFoundError(f"{_desc(want)} not in this file: it has no frames")
            return 0 if scalar else np.zeros(want.shape, np.int64)
        if self._consecutive():
            idx = want - int(fn[0])
            bad = (idx < 0) | (idx >= f)
        else:
            order = np.argsort(fn, kind="stable")
            srt = fn[order]
            pos = np.searchsorted(srt, want, side="left")
            posc = np.minimum(pos, f - 1)
            bad = (pos >= f) | (srt[posc] != want)
            idx = order[posc].astype(np.int64)
        if bad.any():
            missing = np.unique(want[bad])
            raise FrameNotFoundError(
                f"frame {_desc(missing)} not in this file (records {f}, frames "
                f"{int(fn.min())}..{int(fn.max())})")
        return int(idx) if scalar else idx

    def _consecutive(self) -> bool:
        r = self.records
        cache = self.__dict__.get("_consec")
        if cache is not None and cache[0] is r and not r.flags.writeable:
            return cache[1]
        fn = r["frame"]
        ok = bool(len(fn) < 2 or (int(fn[-1]) - int(fn[0]) == len(fn) - 1
                                  and np.all(np.diff(fn.astype(np.int64)) == 1)))
        self.__dict__["_consec"] = (r, ok)
        return ok

    # equality -----------------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, AmbFile):
            return NotImplemented
        return (self.num_bones == other.num_bones and self.num_dummies == other.num_dummies
                and self.fps == other.fps and self.records.shape == other.records.shape
                and self.records.tobytes() == other.records.tobytes())

    __hash__ = None  # type: ignore[assignment]

    # construction -------------------------------------------------------------------
    @classmethod
    def from_arrays(cls, *, fps: int, frame_numbers, root_positions, rotations, dummy_parents,
                    dummy_positions, dummy_rotations, flags=None) -> "AmbFile":
        """Build a file from arrays (for synthetic data, e.g. a fake ``character.amb``).

        Shapes: ``frame_numbers`` (F,), ``root_positions`` (F,3), ``rotations`` (F,B,4),
        ``dummy_positions`` (F,D,3), ``dummy_rotations`` (F,D,4); ``dummy_parents`` is (D,)
        or (F,D) of str/bytes tags of at most 5 bytes (``"NULL"``, ``"b13"``, ``"d3"``);
        ``flags`` (F,) defaults to -1.  Values are stored as int32/float32.
        """
        fnum = np.asarray(frame_numbers)
        if fnum.ndim != 1:
            raise ValueError(f"frame_numbers must be 1-d, got shape {fnum.shape}")
        F = fnum.shape[0]
        rot = np.asarray(rotations, dtype=np.float32)
        if rot.ndim != 3 or rot.shape[0] != F or rot.shape[2] != 4:
            raise ValueError(f"rotations must be (F={F}, B, 4), got {rot.shape}")
        B = rot.shape[1]
        dpos = np.asarray(dummy_positions, dtype=np.float32)
        if dpos.ndim != 3 or dpos.shape[0] != F or dpos.shape[2] != 3:
            raise ValueError(f"dummy_positions must be (F={F}, D, 3), got {dpos.shape}")
        D = dpos.shape[1]
        drot = np.asarray(dummy_rotations, dtype=np.float32)
        if drot.shape != (F, D, 4):
            raise ValueError(f"dummy_rotations must be {(F, D, 4)}, got {drot.shape}")
        root = np.asarray(root_positions, dtype=np.float32)
        if root.shape != (F, 3):
            raise ValueError(f"root_positions must be {(F, 3)}, got {root.shape}")
        tags = np.asarray(dummy_parents)
        if tags.dtype.kind == "U":
            try:
                tags = np.char.encode(tags, "ascii")
            except UnicodeEncodeError:
                raise ValueError("dummy parent tags must be ASCII") from None
        if tags.dtype.kind != "S":
            raise ValueError(f"dummy_parents must be str or bytes tags, got {tags.dtype}")
        if tags.dtype.itemsize > TAG_BYTES and np.any(np.char.str_len(tags) > TAG_BYTES):
            raise ValueError(f"dummy parent tags are at most {TAG_BYTES} bytes")
        if tags.shape not in ((D,), (F, D)):
            raise ValueError(f"dummy_parents must be ({D},) or ({F}, {D}), got {tags.shape}")
        _check_counts(B, D, int(fps), ValueError)
        rec = np.zeros(F, dtype=record_dtype(B, D))
        rec["flag"] = -1 if flags is None else np.asarray(flags, dtype=np.int32).reshape(F)
        rec["frame"] = fnum.astype(np.int32)
        if not np.array_equal(rec["frame"], fnum):
            raise ValueError("frame numbers must fit in int32")
        rec["root_position"] = root
        rec["rotations"] = rot
        rec["dummies"]["parent"] = tags.astype(f"S{TAG_BYTES}")
        rec["dummies"]["position"] = dpos
        rec["dummies"]["rotation"] = drot
        rec.flags.writeable = False
        return cls(B, D, int(fps), rec)


FILE_TYPE = AmbFile


def _desc(nums: np.ndarray) -> str:
    vals = np.asarray(nums).ravel()
    shown = ", ".join(str(int(v)) for v in vals[:8])
    return shown + (f", ... ({vals.size} in all)" if vals.size > 8 else "")


def _check_counts(bones: int, dummies: int, fps: int, exc, path: PathArg = None) -> None:
    def fail(reason: str, offset: int):
        if exc is FormatError:
            raise FormatError(reason, path, offset=offset)
        raise exc(reason)
    if not 0 <= bones <= MAX_BONES:
        fail(f"bone count {bones} is outside 0..{MAX_BONES}", 5)
    if not 0 <= dummies <= MAX_DUMMIES:
        fail(f"dummy count {dummies} is outside 0..{MAX_DUMMIES}", 9)
    if not 0 < fps <= MAX_FPS:
        fail(f"fps {fps} is outside 1..{MAX_FPS}", 17)


def _read_header(head: bytes, total: int, path: PathArg):
    """Validate the header against the file size; return (bones, dummies, frames, fps)."""
    if total < HEADER_SIZE:
        raise FormatError(f"file is {total} bytes, shorter than the {HEADER_SIZE}-byte header",
                          path, offset=total)
    magic, bones, dummies, frames, fps = _HEADER.unpack_from(head, 0)
    if magic != MAGIC:
        raise FormatError(f"expected magic {MAGIC!r}, found {excerpt(magic)}", path, offset=0)
    _check_counts(bones, dummies, fps, FormatError, path)
    if frames < 0:
        raise FormatError(f"frame count {frames} is negative", path, offset=13)
    rs = record_size(bones, dummies)
    body = total - HEADER_SIZE
    expected = frames * rs
    if body != expected:
        if body > expected:
            detail = f"{body - expected} trailing bytes after the last record"
        else:
            whole, part = divmod(body, rs)
            detail = f"the file holds {whole} whole records" + (f" and {part} bytes" if part else "")
        raise FormatError(
            f"header says {frames} frames of {rs} bytes ({bones} bones, {dummies} dummies): expected "
            f"{HEADER_SIZE + expected} bytes in all, found {total} ({detail})",
            path, offset=HEADER_SIZE + min(body, expected))
    return bones, dummies, frames, fps


def parse(data: bytes, path: PathArg = None) -> AmbFile:
    """Parse the bytes of an ``.amb``.  The records stay backed by ``data`` (no copy)."""
    bones, dummies, frames, fps = _read_header(data[:HEADER_SIZE], len(data), path)
    dt = record_dtype(bones, dummies)
    if frames:
        rec = np.frombuffer(data, dtype=dt, count=frames, offset=HEADER_SIZE)
    else:
        rec = np.zeros(0, dtype=dt)
    rec.flags.writeable = False
    return AmbFile(bones, dummies, fps, rec, path=None if path is None else str(path))


def open_mmap(path: Union[str, "os.PathLike[str]"]) -> AmbFile:
    """Open an ``.amb`` memory-mapped (read-only): records are paged in on first use.

    Checks the header exactly like :func:`parse`, and that the path is a regular file
    before opening it (a FIFO would block forever).  The mapping is of the descriptor
    that was checked.  **Caution:** if another program truncates the file while it is
    mapped, touching a record beyond the new end kills the process with SIGBUS; nothing
    in Python can catch that.  The model layer therefore reads a copy
    (:func:`meteor_anim.formats.read`); use this only for files nobody else writes.
    """
    from .files import open_regular
    p = Path(path)
    try:
        with open_regular(p) as f:
            head = f.read(HEADER_SIZE)
            total = os.fstat(f.fileno()).st_size
            bones, dummies, frames, fps = _read_header(head, total, p)
            dt = record_dtype(bones, dummies)
            rec: np.ndarray
            if frames:
                rec = np.memmap(f, dtype=dt, mode="r", offset=HEADER_SIZE, shape=(frames,))
            else:
                rec = np.zeros(0, dtype=dt)
                rec.flags.writeable = False
    except OSError as e:
        raise read_error(p, e) from None
    return AmbFile(bones, dummies, fps, rec, path=str(p))


def check_values(obj: AmbFile, path: PathArg = None, limit: float = MAX_ABS_FLOAT, *,
                 indices: Optional[np.ndarray] = None) -> None:
    """Raise :class:`FormatError` at the byte offset of the first float (position or
    rotation) that is NaN, infinite or beyond ``limit``, naming its record, frame and
    field (``root_position.x``, ``rotations[bone 3].w``, ``dummies[2].position.z``).

    :func:`parse` keeps the records byte-exact and does not look at values (a file is
    read and written back bit for bit, NaN payloads included).  The one rule of the
    project: a record with such a value is refused wherever it is used (the model's
    :func:`~meteor_anim.model.clip.frame_pose`, through which every frame reaches a
    clip, a sample, a render or an export, calls this); nothing is repaired silently.
    ``indices`` limits the check to those records; ``path`` defaults to ``obj.path``.
    """
    path = obj.path if path is None else path
    rec = obj.records
    if not len(rec):
        return
    dt = rec.dtype
    rs = dt.itemsize
    dtf = dt.fields
    if dtf is None:
        raise ValueError(f"records must be a structured array of record_dtype({obj.num_bones}, "
                         f"{obj.num_dummies}), got dtype {dt}")
    rows_of = np.arange(len(rec), dtype=np.int64)
    if indices is not None:
        rows_of = np.unique(np.asarray(indices, dtype=np.int64).ravel())
        if not len(rows_of):
            return
        rec = rec[rows_of]
    ddt = dtf["dummies"][0].base
    # (values, byte offset in the record, floats per item, bytes between items, field name)
    fields = [(rec["root_position"], dtf["root_position"][1], 3, 12, "root_position"),
              (rec["rotations"], dtf["rotations"][1], 4, 16, "rotations")]
    if obj.num_dummies:
        base = dtf["dummies"][1]
        ddf = ddt.fields
        if ddf is None:
            raise ValueError(f"records must be a structured array of record_dtype({obj.num_bones}, "
                             f"{obj.num_dummies}), got dtype {dt}")
        fields += [(rec["dummies"]["position"], base + ddf["position"][1], 3, ddt.itemsize, "position"),
                   (rec["dummies"]["rotation"], base + ddf["rotation"][1], 4, ddt.itemsize, "rotation")]
    first: Optional[Tuple[int, float, str]] = None     # (file offset, value, field)
    for arr, off, width, stride, name in fields:
        if arr.size == 0:
            continue
        flat = arr.reshape(len(rec), -1)
        bad = ~(np.isfinite(flat) & (np.abs(flat) <= limit))
        rows = bad.any(axis=1)
        if not rows.any():
            continue
        r = int(np.argmax(rows))
        c = int(np.argmax(bad[r]))
        item, k = divmod(c, width)
        at = HEADER_SIZE + int(rows_of[r]) * rs + off + item * stride + k * 4
        axis = "wxyz"[k] if width == 4 else "xyz"[k]
        if name == "root_position":
            label = f"root_position.{axis}"
        elif name == "rotations":
            label = f"rotations[bone {item}].{axis}"
        else:
            label = f"dummies[{item}].{name}.{axis}"
        if first is None or at < first[0]:
            first = (at, float(flat[r, c]), label)
    if first is not None:
        at, v, label = first
        r = (at - HEADER_SIZE) // rs
        raise FormatError(f"record {r} (frame {int(obj.records['frame'][r])}) field {label}: value {v!r} "
                          f"is not a finite number within ±{limit:g}", path, offset=at)


def serialize(obj: AmbFile) -> bytes:
    """Header plus the records' bytes, exactly as stored (byte-identical for a parsed file)."""
    _check_counts(obj.num_bones, obj.num_dummies, obj.fps, ValueError)
    if obj.records.dtype != record_dtype(obj.num_bones, obj.num_dummies):
        raise ValueError("records dtype does not match num_bones/num_dummies")
    head = _HEADER.pack(MAGIC, obj.num_bones, obj.num_dummies, len(obj.records), obj.fps)
    return head + obj.records.tobytes()
