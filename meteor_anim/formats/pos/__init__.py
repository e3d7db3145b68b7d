"""Reader and writer for ``.pos``, the action table of a Meteor Blade character.

A ``.pos`` file lists numbered poses (moves).  Each names a frame range in an
``.amb`` file plus timing segments, attack volumes, weapon trails and combo windows.
The full specification is in ``docs/formats.md`` §4.

Design notes (why the code looks the way it does):

* Speed: P0.pos has ~18k lines and must parse in well under 20 ms, so the main loop
  works on ``bytes.split()`` tokens and handles the common ``Key value`` line inline,
  collecting values in a dict per block and building each dataclass once, at its
  ``}``.  Any line that is not plain (braces glued to words, comments, quoted
  strings, unknown keys) goes through a careful tokenizer and the general token
  processor.  Both paths share one state, so the fast path is only a shortcut
  (``_FAST = False`` switches it off; the tests compare the two).  Byte checks use
  int needles (``95 in tok``): a bytes needle costs six times as much.
* Fidelity: every pose keeps a handle on the exact bytes it was read from
  (``Pose._raw``, sliced on demand).  The writer emits those bytes again when the
  pose still equals what they parse to, and otherwise regenerates the pose in the
  game's layout, re-reading the original bytes to recover the pose's own keyword
  spellings and item order.  So an unedited file is written back byte for byte.
* Memory: the only per-line structure is the list of lines (8 bytes a line); line
  offsets are computed only when the writer needs them.
* No recursion: nesting is tracked with states and a depth counter, so a hostile
  file cannot exhaust the stack.

Modules: :mod:`.data` (the classes), :mod:`.names` (Big5/GBK), :mod:`.grammar` (key
tables, converters, limits), :mod:`.parser`, :mod:`.writer`.
"""
from __future__ import annotations

from .data import FILE_TYPE, Attack, Drag, NextPose, Pose, PosFile, Segment, effective_speed
from .grammar import MAX_BONES, MAX_DEPTH, MAX_FILE_BYTES
from .names import decode_name
from .parser import parse
from .writer import serialize

__all__ = ["Segment", "Attack", "Drag", "NextPose", "Pose", "PosFile", "FILE_TYPE",
           "parse", "serialize", "decode_name", "MAX_FILE_BYTES", "MAX_DEPTH", "MAX_BONES", "effective_speed"]
