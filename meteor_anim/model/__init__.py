"""What the runtime needs, built once from format objects: skeleton, mesh, clips, characters."""
from .character import Character, load_character
from .clip import Clip, ClipError, build_clip
from .folder import GameFolder
from .mesh import Mesh
from .skeleton import Skeleton
from .timing import Timeline

__all__ = ["Character", "load_character", "Clip", "ClipError", "build_clip", "GameFolder", "Mesh",
           "Skeleton", "Timeline"]
