"""What the runtime needs, built once from format objects: skeleton, mesh, clips, characters."""
from .character import Character, load_character
from .clock import TimingTable
from .clip import Clip, ClipError, build_clip
from .folder import GameFolder
from .mesh import Mesh
from .skeleton import Skeleton
from .timing import NotPlayableError, PoseTiming, Timeline

__all__ = ["Character", "load_character", "Clip", "ClipError", "build_clip", "GameFolder", "Mesh",
           "Skeleton", "Timeline", "PoseTiming", "TimingTable", "NotPlayableError"]
