"""The game's controls as facts: the key map, which rows each weapon accepts, which poses
take input.

The combo table itself (``characteract``: groups = rows, links) is a game file
(:mod:`meteor_anim.formats.characteract`); what turns key presses into its rows is not in
the game's files.  The remake (``365082218/meteor_original_ios``; line numbers from its HEAD
as read for issue 30) keeps it in code and in ``Assets/Resources/Input.json``, and this
module records it, so the library needs no remake file:

* :data:`KEY_SEQUENCES`: ``Input.json`` ``InputData`` 1-20: the key sequence
  (``InputString``), the rows it selects on the ground (``Lines``) and in the air
  (``LinesAir``), and its name (``Desc``).  ``Assets/Script/table/InputBase.cs``
  (``InputModule``, about 232-307) reads them; W/A/S/D/J map to KL_KeyW/A/S/D and
  KL_Attack (about 245-262).  ActionInterrupt.cs ``GetSlashNode`` (about 246-303) holds a
  copy for the AI that differs in one place: its down-attack list ends with row 24, which
  ``Input.json`` lacks; the player's keys use ``Input.json``.
* :data:`WEAPON_ROWS`: ``Assets/Meteor/MeteorController.cs`` ``CheckPos`` (about 327-985):
  per weapon type, the rows its owner may start and the anger (``AngryValue``) each costs;
  the heaven lance's rows also need its stance (``GetWeaponSubType``, about 768-860).
* :data:`START_POSES`: ActionInterrupt.cs ``Init`` (about 414-512): poses from which the
  first pose of every group may start, as from idle (pose 0).
* :data:`AS_IDLE`: InputBase.cs ``Check`` (about 95-105): dodges, rolls (164-179), lying on
  the floor (112-113) and ready poses are looked up as idle.
* which poses take input at all (MeteorController.cs ``AcceptInput``) is the input gate's
  table, :mod:`meteor_anim.model.input_gate`; what it leaves to the key table (a pose
  without NextPose takes input when the table lists moves for it) is
  :func:`meteor_anim.model.combos.accepts_input`.
* :data:`JUMP_POSES`, :data:`DEFENCE_POSES`: the remake's ``CommonAction`` ids (ActionInterrupt.cs
  about 24-157) for the jump (``K``, InputBase.cs about 262 names it) and defence keys.

How a press picks the move (InputBase.cs ``InputModule.OnKeyDown`` about 332-344 and
``InputItem.Check`` about 73-195): the sequences are tried from the 20th down to the 1st;
each one the keys complete looks, row by row in its list order, for the first link of the
current pose that lies in that row and that the weapon accepts.  See
:func:`meteor_anim.model.combos.select`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, FrozenSet, Optional, Tuple

__all__ = ["KeySequence", "KEY_SEQUENCES", "KEYS", "DIRECTIONS", "ATTACK", "JUMP", "DEFENCE",
           "WEAPONS", "WEAPON_NAMES", "WeaponRow", "WEAPON_ROWS", "START_POSES", "AS_IDLE", "IDLE",
           "JUMP_POSES", "DEFENCE_POSES", "row_weapons"]

#: the game's letters: directions relative to the facing, attack, jump, defence
DIRECTIONS = "WASD"
ATTACK = "J"
JUMP = "K"
DEFENCE = "L"
KEYS = DIRECTIONS + ATTACK + JUMP + DEFENCE
IDLE = 0


@dataclass(frozen=True)
class KeySequence:
    """One entry of the key map: ``keys`` selects rows ``ground`` / ``air``, tried in order."""

    index: int
    keys: str
    ground: Tuple[int, ...]
    air: Tuple[int, ...]
    name: str              # Input.json Desc (Chinese)
    english: str


def _rows(text: str) -> Tuple[int, ...]:
    return tuple(int(x) for x in text.split(",") if x)


#: Input.json InputData 1..20 (Idx, InputString, Lines, LinesAir, Desc)
KEY_SEQUENCES: Tuple[KeySequence, ...] = tuple(KeySequence(i, k, _rows(g), _rows(a), n, e) for i, k, g, a, n, e in (
    (1, "J", "1,5,9,13,25,35,48,61,73,91,95,101,108,123", "85,22,32,46,59,107,122,105", "攻击", "attack"),
    (2, "SJ", "3,7,11,19,37,84,49,63,75,92,98,113,125", "24,33,47,60,72,83,106,109,126", "下攻击", "down attack"),
    (3, "AJ", "16,28,38,64,89,100", "", "左攻击", "left attack"),
    (4, "DJ", "15,29,39,65,93,99", "", "右攻击", "right attack"),
    (5, "WJ", "2,6,10,14,26,36,50,62,74,96,124", "87,23", "上攻击", "up attack"),
    (6, "SSJ", "88,40,52,68,78,94,114,140,90", "150,133", "下下攻击", "down-down attack"),
    (7, "WWJ", "20,27,43,54,66,77,97,117,137,160", "130", "上上攻击", "up-up attack"),
    (8, "AAJ", "139,111", "132", "左左攻击", "left-left attack"),
    (9, "DDJ", "138,112", "131", "右右攻击", "right-right attack"),
    (10, "SWJ", "143,147,145,18,30,41,53,67,76,102,159,116,134", "144,146", "下上攻击", "down-up attack"),
    (11, "WSJ", "42,103,118,127", "34", "上下攻击", "up-down attack"),
    (12, "ADJ", "17,55,151,69,79,110,142", "", "左右攻击", "left-right attack"),
    (13, "DAJ", "152,51,155,80", "", "右左攻击", "right-left attack"),
    (14, "ADSJ", "71,81,120,128,154", "", "左右下攻击", "left-right-down attack"),
    (15, "SADJ", "21", "", "下左右攻击", "down-left-right attack"),
    (16, "ADWJ", "70,115,148,45,57,157,135", "", "左右上攻击", "left-right-up attack"),
    (17, "SSWJ", "121,56,104,129,156,82,149", "", "下下上攻击", "down-down-up attack"),
    (18, "SWWJ", "158,58,119,4,8,12,31,44,141", "", "下上上攻击", "down-up-up attack"),
    (19, "WWWJ", "153", "", "上上上攻击", "up-up-up attack"),
    (20, "ADWSJ", "136", "", "左右上下攻击", "left-right-up-down attack"),
))

#: weapon name -> (EquipWeaponType code, Chinese name): Assets/Meteor/Common.cs about 187-203
WEAPONS: Dict[str, Tuple[int, str]] = {
    "sword": (0, "剑"), "knife": (1, "匕首"), "gun": (2, "火枪"), "dart": (3, "飞镖"), "hammer": (4, "锤子"),
    "blade": (5, "刀"), "guillotines": (6, "血滴子"), "lance": (7, "长枪"), "brahchthrust": (8, "分水刺"),
    "heaven_lance": (9, "乾坤刀"), "gloves": (10, "拳套"), "ninja_sword": (11, "忍刀"),
}
WEAPON_NAMES = tuple(WEAPONS)


@dataclass(frozen=True)
class WeaponRow:
    """A row a weapon accepts: the anger it costs, and the heaven lance's stance (None: any)."""

    row: int
    anger: int = 0
    stance: Optional[int] = None


def _w(*spec) -> Dict[int, WeaponRow]:
    out: Dict[int, WeaponRow] = {}
    for item in spec:
        if isinstance(item, range):
            out.update((r, WeaponRow(r)) for r in item)
        elif isinstance(item, int):
            out[item] = WeaponRow(item)
        else:
            out[item[0]] = WeaponRow(*item)
    return out


#: weapon -> row -> WeaponRow: MeteorController.cs CheckPos (knife 342, blade 404, dart 454,
#: gun 497, guillotines 536, brahchthrust 576, sword 623, lance 671, hammer 719, heaven lance
#: 768, gloves 861, ninja sword 916)
WEAPON_ROWS: Dict[str, Dict[int, WeaponRow]] = {
    "knife": _w(25, 32, 26, 27, 28, 29, 30, (31, 100), 84, 33, 34, (88, 60), (150, 60)),
    "blade": _w(range(61, 71), (71, 100), 72, (155, 60), (156, 60), 59),
    "dart": _w(1, (143, 60), 85, (4, 100), 2, 3, 87, (144, 60)),
    "gun": _w(5, 6, (7, 20), (8, 100), (147, 60), 59),
    "guillotines": _w(9, 10, 11, (12, 100), (145, 60), (146, 60), 59),
    "brahchthrust": _w(range(13, 21), (21, 100), 22, 23, 24, (148, 60), (149, 60)),
    "sword": _w(range(35, 45), (45, 100), 46, 47, (151, 60), (152, 60)),
    "lance": _w(range(48, 58), (58, 100), 59, 60, (153, 60), (154, 60)),
    "hammer": _w(range(73, 82), (82, 100), 83, (157, 60), (158, 100), 59),
    "heaven_lance": _w((89, 0, 0), (90, 0, 0), (91, 0, 0), (92, 0, 0), (93, 0, 1), (94, 0, 1), (95, 0, 1),
                       (96, 0, 1), (97, 0, 1), (98, 0, 1), (99, 0, 2), (100, 0, 2), (101, 0, 2), (102, 0, 2),
                       (103, 0, 2), (104, 100, 2), 105, 106, (159, 60, 1), (160, 60, 0)),
    "gloves": _w(range(107, 115), (115, 60), range(116, 120), (120, 100), (121, 100)),
    "ninja_sword": _w(range(122, 128), (128, 50), range(129, 136), (136, 50), range(137, 141), (141, 50),
                      (142, 10)),
}


def row_weapons(row: int) -> Tuple[str, ...]:
    """The weapons that accept ``row`` (several share 59, the heavy weapons' air kick)."""
    return tuple(w for w, rows in WEAPON_ROWS.items() if row in rows)


def _ids(*parts) -> FrozenSet[int]:
    return frozenset(i for p in parts for i in (p if isinstance(p, (range, frozenset)) else (p,)))


#: ready poses (ActionManager.IsReadyAction, PoseStatus.cs about 64-70)
_READY = _ids(range(1, 10), range(400, 405))
#: ActionInterrupt.Init's "level 0": started like idle, they may start every group's first pose
START_POSES: FrozenSet[int] = _ids(10, _READY, range(40, 89), 112, 113, 117, range(140, 149), range(150, 176),
                                   range(501, 513), range(176, 180))
#: looked up as idle by InputItem.Check (dodges and rolls 164-179, on the floor 112-113, ready poses)
AS_IDLE: FrozenSet[int] = _ids(range(164, 180), 112, 113, _READY)

#: K: CommonAction Jump 151 (forward / no direction), JumpRight 153, JumpLeft 155, JumpBack 157
JUMP_POSES: Dict[str, int] = {"": 151, "W": 151, "D": 153, "A": 155, "S": 157}
#: L: the weapon's defence pose (CommonAction DartDefence 11 ... HammerDefence 19, 480-482)
DEFENCE_POSES: Dict[str, int] = {"dart": 11, "guillotines": 12, "gun": 13, "brahchthrust": 14, "knife": 15,
                                 "sword": 16, "lance": 17, "blade": 18, "hammer": 19, "gloves": 480,
                                 "heaven_lance": 481, "ninja_sword": 482}
