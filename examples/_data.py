"""Where the examples find game data: METEOR_DATA, else ../shared/meteor-data beside the repo."""
import os
from pathlib import Path

DATA = Path(os.environ.get("METEOR_DATA", Path(__file__).resolve().parents[1] / ".." / "shared" / "meteor-data"))
CHARACTERS = DATA / "characters"
