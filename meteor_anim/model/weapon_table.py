"""The game's weapon table: which model files make each weapon item, which poses belong to
each weapon type, and each character's own weapon.

Facts from the Unity remake (``365082218/meteor_original_ios``, commit fd705f38), listed here
so the library needs none of its files:

* :data:`WEAPONS` -- ``Tools/Xlsx/Weapon.xlsx`` (sheet WeaponData, rows 4-177; fields named
  by ``Assets/Code/Datas/Weapon.cs``: ``ID, Name, WeaponL, TextureL, WeaponR, TextureR,
  PosAWL, PosAWR, PosBWL, PosBWR``), each row's weapon type from ``Tools/Xlsx/Item.xlsx``
  (sheet ItemData, column ``SubType`` of the item whose ``Idx`` is the row's ID; every
  weapon item's ``UnitId`` equals its ``Idx``).  No row overrides a texture (TextureL/R are
  empty in all 165 rows), so they are not listed.  Row 121 (``W7_42`` without an ID) is left
  out: no item can name it.  ``WeaponLoader.EquipWeapon`` (about lines 198-225) loads the
  left/right models of the item's *weapon pose*: 0 = ``WeaponL/R``, 1 = ``PosAWL/R``,
  2 = ``PosBWL/R`` -- so paired models (``W8_0l``/``W8_0r``; the four forms
  ``W9_0a``/``W9_0b``/``W9_0l``/``W9_0r``) are one weapon item.
* :data:`WEAPON_TYPES` -- ``Assets/Meteor/Common.cs`` lines 187-203 (``EquipWeaponType``);
  the number is also the file prefix: type N's models are ``wN_*``.
* :data:`TYPE_POSES` -- the poses the remake picks by weapon type: ready (guard) pose,
  ``Assets/Meteor/ResLoader/PoseStatus.cs`` lines 486-504 with the numbers of
  ``ActionInterrupt.cs`` lines 26-44; defence, PoseStatus.cs 680-690 with
  ActionInterrupt.cs 132-143; the big special move, ``ActionInterrupt.cs`` ``GetSkillPose``
  lines 342-386.
* :data:`CHARACTER_WEAPONS` -- the remake's tables give no weapon per character model
  (``Model.xlsx`` has Id, Name, Pivot, Height only); its unit scripts do:
  ``Assets/Resource/Script/Resources/*.txt`` set ``Model = M`` and ``Weapon = W`` (lines
  4-5), W an item ``Idx`` (``MeteorUnit.cs`` about 1136: ``MakeEquip(Attr.Weapon)``).
  Listed: for each model, the first script whose W is a weapon item of the table, taking
  the arena scripts ``npc31_*`` first, then the roster ``npc1000_*``, then the others by
  name.  Model 0 (孟星魂, ``P0``) has no such script (``npc1000_7.txt`` gives 10, which is no
  item: the remake logs "需要加载的武器不存在" and equips nothing), so P0 has no weapon of its
  own; ``Sword.txt``/``Dagger.txt`` use another numbering (6 and 5, darts by the table) and
  lose to the scripts above where a model has both (model 19 keeps ``Sword.txt``'s 6).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

from ..errors import MeteorError

__all__ = ["WeaponItem", "WEAPONS", "WEAPON_TYPES", "TYPE_POSES", "CHARACTER_WEAPONS", "weapon_item",
           "item_for_model", "own_weapon", "model_type"]


@dataclass(frozen=True)
class WeaponItem:
    """One row of the weapon table."""

    id: int
    type: int                       #: weapon type (:data:`WEAPON_TYPES`)
    name: str
    left: Optional[str]             #: WeaponL (weapon pose 0)
    right: Optional[str]            #: WeaponR (weapon pose 0)
    pos_a_left: Optional[str] = None
    pos_a_right: Optional[str] = None
    pos_b_left: Optional[str] = None
    pos_b_right: Optional[str] = None

    def models(self, pose: int = 0) -> Tuple[Optional[str], Optional[str]]:
        """(left, right) model names the remake loads for weapon pose 0, 1 (A) or 2 (B)."""
        if pose == 0:
            return self.left, self.right
        if pose == 1:
            return self.pos_a_left, self.pos_a_right
        if pose == 2:
            return self.pos_b_left, self.pos_b_right
        raise ValueError(f"weapon pose {pose} is not 0, 1 or 2")

    @property
    def poses(self) -> List[int]:
        """The weapon poses that name at least one model."""
        return [p for p in (0, 1, 2) if any(self.models(p))]

    @property
    def all_models(self) -> List[str]:
        return [m for p in (0, 1, 2) for m in self.models(p) if m]


#: EquipWeaponType: number -> (name in the remake, name in the game)
WEAPON_TYPES: Dict[int, Tuple[str, str]] = {
    0: ("Sword", "剑"), 1: ("Knife", "匕首"), 2: ("Gun", "火枪"), 3: ("Dart", "飞镖"), 4: ("Hammer", "锤子"),
    5: ("Blade", "刀"), 6: ("Guillotines", "血滴子"), 7: ("Lance", "长枪"), 8: ("Brahchthrust", "分水刺"),
    9: ("HeavenLance", "乾坤刀"), 10: ("Gloves", "拳套"), 11: ("NinjaSword", "忍刀"),
}

#: weapon type -> {"ready": pose (HeavenLance: one per weapon pose), "defence": pose or None, "skill": pose}
TYPE_POSES: Dict[int, Dict[str, object]] = {
    0: {"ready": 6, "defence": 16, "skill": 368},
    1: {"ready": 5, "defence": 15, "skill": 259},
    2: {"ready": 2, "defence": None, "skill": 216},
    3: {"ready": 1, "defence": None, "skill": 203},
    4: {"ready": 9, "defence": 19, "skill": 325},
    5: {"ready": 8, "defence": 18, "skill": 310},
    6: {"ready": 3, "defence": None, "skill": 224},
    7: {"ready": 7, "defence": 17, "skill": 293},
    8: {"ready": 4, "defence": 14, "skill": 244},
    9: {"ready": (401, 402, 403), "defence": 481, "skill": 451},
    10: {"ready": 400, "defence": 480, "skill": 421},
    11: {"ready": 404, "defence": 482, "skill": 474},
}

#: (ID, type, Name, WeaponL, WeaponR, PosAWL, PosAWR, PosBWL, PosBWR), Weapon.xlsx row order
_ROWS = (
    (1, 3, '飞镖-七星', None, 'W3_0', None, None, None, None),  # row 4
    (2, 3, '飞镖-青牙', None, 'W3_1', None, None, None, None),  # row 5
    (3, 3, '飞镖-寒冰', None, 'W3_2', None, None, None, None),  # row 6
    (4, 3, '飞镖-飛蝠', None, 'W3_3', None, None, None, None),  # row 7
    (5, 3, '飞镖-雪球', None, 'W3_4', None, None, None, None),  # row 8
    (6, 3, '铃铛', None, 'W3_5', None, None, None, None),  # row 9
    (61, 6, '血滴子-旋風', None, 'W6_0', None, None, None, None),  # row 10
    (62, 6, '血滴子-血滴', None, 'W6_1', None, None, None, None),  # row 11
    (63, 6, '血滴子-日光', None, 'W6_2', None, None, None, None),  # row 12
    (64, 6, '血滴子-圓月', None, 'W6_3', None, None, None, None),  # row 13
    (65, 6, '血滴子-飛碟', None, 'W6_4', None, None, None, None),  # row 14
    (121, 2, '火枪-怒火', None, 'W2_0', None, None, None, None),  # row 16
    (122, 2, '火枪-蛟龍', None, 'W2_1', None, None, None, None),  # row 17
    (123, 2, '火枪-奪命', None, 'W2_2', None, None, None, None),  # row 18
    (124, 2, '火枪-殺意', None, 'W2_3', None, None, None, None),  # row 19
    (125, 2, '火枪-拉炮', None, 'W2_4', None, None, None, None),  # row 20
    (181, 8, '双刺-峨嵋', 'W8_0l', 'W8_0r', None, None, None, None),  # row 22
    (182, 8, '双刺-刃牙', 'W8_1l', 'W8_1r', None, None, None, None),  # row 23
    (183, 8, '双刺-火舌', 'W8_2l', 'W8_2r', None, None, None, None),  # row 24
    (184, 8, '双刺-虎爪', 'W8_3l', 'W8_3r', None, None, None, None),  # row 25
    (185, 8, '双刺-星星', 'W8_4l', 'W8_4r', None, None, None, None),  # row 26
    (241, 1, '匕-蛇吻', None, 'W1_0', None, None, None, None),  # row 29
    (242, 1, '匕-嗜魂', None, 'W1_1', None, None, None, None),  # row 30
    (243, 1, '匕-金鋼', None, 'W1_2', None, None, None, None),  # row 31
    (244, 1, '匕-炎玉', None, 'W1_3', None, None, None, None),  # row 32
    (245, 1, '匕-拐杖糖', None, 'W1_4', None, None, None, None),  # row 33
    (246, 1, '匕-焰莲', None, 'W1_5', None, None, None, None),  # row 34
    (247, 1, '匕-钝齿', None, 'W1_6', None, None, None, None),  # row 35
    (248, 1, '匕-寒铁', None, 'W1_7', None, None, None, None),  # row 36
    (249, 1, '匕首-锋芒', None, 'W1_8', None, None, None, None),  # row 37
    (250, 1, '匕首-锋刃', None, 'W1_9', None, None, None, None),  # row 38
    (251, 1, '匕首-黑铁', None, 'W1_10', None, None, None, None),  # row 39
    (252, 1, '匕首-金钥匙', None, 'W1_11', None, None, None, None),  # row 40
    (253, 1, '匕首-冷月', None, 'W1_12', None, None, None, None),  # row 41
    (301, 0, '剑[林]-碧血', None, 'W0_0', None, None, None, None),  # row 42
    (302, 0, '剑[火]-修羅', None, 'W0_1', None, None, None, None),  # row 43
    (303, 0, '剑[山]-焰魔', None, 'W0_2', None, None, None, None),  # row 44
    (304, 0, '剑[风]-龍吟', None, 'W0_3', None, None, None, None),  # row 45
    (305, 0, '剑-仙女棒', None, 'W0_4', None, None, None, None),  # row 46
    (306, 0, '裴旻剑', None, 'W0_5', None, None, None, None),  # row 47
    (307, 0, '辟邪剑', None, 'W0_6', None, None, None, None),  # row 48
    (308, 0, '太极', None, 'W0_7', None, None, None, None),  # row 49
    (309, 0, '凝碧', None, 'W0_8', None, None, None, None),  # row 50
    (310, 0, '凝霞-刀剑', None, 'W0_9', None, None, None, None),  # row 51
    (311, 0, '凝青', None, 'W0_10', None, None, None, None),  # row 52
    (312, 0, '凝霜', None, 'W0_11', None, None, None, None),  # row 53
    (313, 0, '漠白', None, 'W0_12', None, None, None, None),  # row 54
    (314, 0, '霜白', None, 'W0_13', None, None, None, None),  # row 55
    (315, 0, '桃木', None, 'W0_14', None, None, None, None),  # row 56
    (316, 0, '太极', None, 'W0_15', None, None, None, None),  # row 57
    (317, 0, '百炼', None, 'W0_16', None, None, None, None),  # row 58
    (318, 0, '蓝剑', None, 'W0_17', None, None, None, None),  # row 59
    (319, 0, '龙蝎', None, 'W0_18', None, None, None, None),  # row 60
    (320, 0, '龙形剑', None, 'W0_19', None, None, None, None),  # row 61
    (321, 0, '湛卢', None, 'W0_20', None, None, None, None),  # row 62
    (322, 0, '红剑', None, 'W0_21', None, None, None, None),  # row 63
    (323, 0, '金翎剑', None, 'W0_22', None, None, None, None),  # row 64
    (324, 0, '雷刺', None, 'W0_23', None, None, None, None),  # row 65
    (325, 0, '青虹', None, 'W0_24', None, None, None, None),  # row 66
    (326, 0, '青锋', None, 'W0_25', None, None, None, None),  # row 67
    (327, 0, '七星', None, 'W0_26', None, None, None, None),  # row 68
    (328, 0, '承影', None, 'W0_27', None, None, None, None),  # row 69
    (329, 0, '王者之剑', None, 'W0_28', None, None, None, None),  # row 70
    (330, 0, '石中剑', None, 'W0_29', None, None, None, None),  # row 71
    (331, 0, '剑', None, 'W0_30', None, None, None, None),  # row 72
    (332, 0, '星芒', None, 'W0_31', None, None, None, None),  # row 73
    (333, 0, '阴阳剑', None, 'W0_32', None, None, None, None),  # row 74
    (334, 0, '紫霄', None, 'W0_33', None, None, None, None),  # row 75
    (335, 0, '松纹剑', None, 'W0_34', None, None, None, None),  # row 76
    (336, 0, '青钢剑', None, 'w0_35', None, None, None, None),  # row 77
    (337, 0, '魔剑', None, 'W0_36', None, None, None, None),  # row 78
    (361, 7, '长枪-戰戢', None, 'W7_0', None, None, None, None),  # row 79
    (362, 7, '长枪-偃月', None, 'W7_1', None, None, None, None),  # row 80
    (363, 7, '长枪-七煞', None, 'W7_2', None, None, None, None),  # row 81
    (364, 7, '长枪-蝎毒', None, 'W7_3', None, None, None, None),  # row 82
    (365, 7, '长枪-雪地鏟', None, 'W7_4', None, None, None, None),  # row 83
    (366, 7, '长枪-炽血', None, 'W7_5', None, None, None, None),  # row 84
    (367, 7, '火焰斩马枪', None, 'W7_6', None, None, None, None),  # row 85
    (368, 7, '方天', None, 'W7_7', None, None, None, None),  # row 86
    (369, 7, '战缨', None, 'W7_8', None, None, None, None),  # row 87
    (370, 7, '火云三尖枪', None, 'W7_9', None, None, None, None),  # row 88
    (371, 7, '战魂', None, 'W7_10', None, None, None, None),  # row 89
    (372, 7, '冰魄三尖枪', None, 'W7_11', None, None, None, None),  # row 90
    (373, 7, '红枪', None, 'W7_12', None, None, None, None),  # row 91
    (374, 7, '蓝钢', None, 'W7_13', None, None, None, None),  # row 92
    (375, 7, '湛铁', None, 'W7_14', None, None, None, None),  # row 93
    (376, 7, '朱缨枪', None, 'W7_15', None, None, None, None),  # row 94
    (377, 7, '龙胆亮银枪', None, 'W7_16', None, None, None, None),  # row 95
    (378, 7, '三叉戟', None, 'W7_17', None, None, None, None),  # row 96
    (379, 7, '亮银塑', None, 'W7_18', None, None, None, None),  # row 97
    (380, 7, '地火玄卢枪', None, 'W7_19', None, None, None, None),  # row 98
    (381, 7, '佛母紫金枪', None, 'W7_20', None, None, None, None),  # row 99
    (382, 7, '死亡钩镰', None, 'W7_21', None, None, None, None),  # row 100
    (383, 7, '冰封', None, 'W7_22', None, None, None, None),  # row 101
    (384, 7, '横斩', None, 'W7_23', None, None, None, None),  # row 102
    (385, 7, '沥泉', None, 'W7_24', None, None, None, None),  # row 103
    (386, 7, '飞鱼斩', None, 'W7_25', None, None, None, None),  # row 104
    (387, 7, '青龙斩', None, 'W7_26', None, None, None, None),  # row 105
    (388, 7, '雁翎枪', None, 'W7_27', None, None, None, None),  # row 106
    (389, 7, '火焰钩镰枪', None, 'W7_28', None, None, None, None),  # row 107
    (390, 7, '黄龙斩', None, 'W7_29', None, None, None, None),  # row 108
    (391, 7, '朴刀', None, 'W7_30', None, None, None, None),  # row 109
    (392, 7, '青锋斩', None, 'W7_31', None, None, None, None),  # row 110
    (393, 7, '凤翅镏金镋', None, 'W7_32', None, None, None, None),  # row 111
    (394, 7, '天命战戟', None, 'W7_33', None, None, None, None),  # row 112
    (395, 7, '化龙擎天戟', None, 'W7_34', None, None, None, None),  # row 113
    (396, 7, '天龙破城戟', None, 'W7_35', None, None, None, None),  # row 114
    (397, 7, '双铁戟', None, 'W7_36', None, None, None, None),  # row 115
    (398, 7, '五钩神飞枪', None, 'W7_37', None, None, None, None),  # row 116
    (399, 7, '亮银三叉戟', None, 'W7_38', None, None, None, None),  # row 117
    (400, 7, '双月锁金戟', None, 'W7_39', None, None, None, None),  # row 118
    (401, 7, '铁戈-枪类最初级武器', None, 'W7_40', None, None, None, None),  # row 119
    (402, 7, '黑铁斧戟', None, 'w7_41', None, None, None, None),  # row 120
    (421, 5, '刀-斬鐵', None, 'W5_0', None, None, None, None),  # row 126
    (422, 5, '刀-紫鱗', None, 'W5_1', None, None, None, None),  # row 127
    (423, 5, '刀-狂怒', None, 'W5_2', None, None, None, None),  # row 128
    (424, 5, '刀-逆刃', None, 'W5_3', None, None, None, None),  # row 129
    (425, 5, '刀-抓扒子', None, 'W5_4', None, None, None, None),  # row 130
    (426, 5, '枯骨刀[新增]', None, 'W5_5', None, None, None, None),  # row 131
    (427, 5, '鬼头刀', None, 'W5_6', None, None, None, None),  # row 132
    (428, 5, '骨刺', None, 'W5_7', None, None, None, None),  # row 133
    (429, 5, '破魂', None, 'W5_8', None, None, None, None),  # row 134
    (430, 5, '破炎', None, 'W5_9', None, None, None, None),  # row 135
    (431, 5, '破刃', None, 'W5_10', None, None, None, None),  # row 136
    (432, 5, '破翎', None, 'W5_11', None, None, None, None),  # row 137
    (433, 5, '寒霜', None, 'W5_12', None, None, None, None),  # row 138
    (434, 5, '寒银', None, 'W5_13', None, None, None, None),  # row 139
    (435, 5, '劈水', None, 'W5_14', None, None, None, None),  # row 140
    (436, 5, '劈山', None, 'W5_15', None, None, None, None),  # row 141
    (437, 5, '伏羲巨剑', None, 'W5_16', None, None, None, None),  # row 142
    (438, 5, '寒冰斩', None, 'W5_17', None, None, None, None),  # row 143
    (439, 5, '虎骨刀', None, 'W5_18', None, None, None, None),  # row 144
    (440, 5, '金丝大环刀', None, 'W5_19', None, None, None, None),  # row 145
    (441, 5, '逆鳞', None, 'W5_20', None, None, None, None),  # row 146
    (442, 5, '睚眦', None, 'w5_21', None, None, None, None),  # row 147
    (481, 4, '锤-流星', None, 'W4_0', None, None, None, None),  # row 148
    (482, 4, '锤-破山', None, 'W4_1', None, None, None, None),  # row 149
    (483, 4, '锤-地動', None, 'W4_2', None, None, None, None),  # row 150
    (484, 4, '锤-狼牙', None, 'W4_3', None, None, None, None),  # row 151
    (485, 4, '锤-棒棒糖', None, 'W4_4', None, None, None, None),  # row 152
    (486, 4, '锤子-雷神', None, 'W4_5', None, None, None, None),  # row 153
    (487, 4, '锤子-巨影', None, 'W4_6', None, None, None, None),  # row 154
    (488, 4, '锤子-金刚', None, 'W4_7', None, None, None, None),  # row 155
    (489, 4, '碎石', None, 'W4_8', None, None, None, None),  # row 156
    (490, 4, '莲花法锤', None, 'W4_9', None, None, None, None),  # row 157
    (491, 4, '巨锥', None, 'W4_10', None, None, None, None),  # row 158
    (492, 4, '浑金', None, 'W4_11', None, None, None, None),  # row 159
    (541, 9, '乾坤A', None, 'W9_0b', None, 'W9_0a', 'W9_0l', 'W9_0r'),  # row 160
    (542, 9, '乾坤B', None, 'W9_1b', None, 'W9_1a', 'W9_1l', 'W9_1r'),  # row 161
    (543, 9, '乾坤C', None, 'W9_2b', None, 'W9_2a', 'W9_2l', 'W9_2r'),  # row 162
    (544, 9, '乾坤D', None, 'W9_3b', None, 'W9_3a', 'W9_3l', 'w9_3r'),  # row 163
    (545, 9, '霓凰乾坤刀', None, 'W9_4b', None, 'W9_4a', 'W9_4l', 'W9_4r'),  # row 164
    (601, 10, '拳套-指虎林', 'W10_0l', 'W10_0r', None, None, None, None),  # row 165
    (602, 10, '拳套-指虎火', 'W10_1l', 'W10_1r', None, None, None, None),  # row 166
    (603, 10, '拳套-指虎山', 'W10_2l', 'W10_2r', None, None, None, None),  # row 167
    (604, 10, '拳套-指虎風', 'W10_3l', 'W10_3r', None, None, None, None),  # row 168
    (605, 10, '折骨双扇', 'W10_4l', 'W10_4r', None, None, None, None),  # row 169
    (606, 10, '拳盾', 'W10_5l', 'W10_5r', None, None, None, None),  # row 170
    (607, 10, '刃爪', 'W10_6l', 'W10_6r', None, None, None, None),  # row 171
    (608, 10, '虎爪', 'W10_7l', 'W10_7r', None, None, None, None),  # row 172
    (661, 11, '忍刀-忍刀林', None, 'W11_0', None, None, None, None),  # row 173
    (662, 11, '忍刀-忍刀火', None, 'W11_1', None, None, None, None),  # row 174
    (663, 11, '忍刀-忍刀山', None, 'W11_2', None, None, None, None),  # row 175
    (664, 11, '忍刀-忍刀風', None, 'W11_3', None, None, None, None),  # row 176
    (665, 11, '剔骨', None, 'W11_4', None, None, None, None),  # row 177
)

#: item id -> row
WEAPONS: Dict[int, WeaponItem] = {r[0]: WeaponItem(*r) for r in _ROWS}

#: character model -> (weapon item id, the unit script that gives it, under Assets/Resource/Script/Resources/)
CHARACTER_WEAPONS: Dict[int, Tuple[int, str]] = {
    1: (246, "npc1000_5.txt lines 4-5"),
    3: (4, "npc03_02.txt lines 4-5"),
    6: (608, "npc31_07.txt lines 4-5"),
    7: (306, "npc23_03.txt lines 4-5"),
    8: (376, "npc31_03.txt lines 4-5"),
    10: (665, "npc31_08.txt lines 4-5"),
    11: (326, "npc31_01.txt lines 4-5"),
    12: (246, "npc31_04.txt lines 4-5"),
    14: (427, "npc31_02.txt lines 4-5"),
    18: (492, "npc31_06.txt lines 4-5"),
    19: (6, "Sword.txt lines 4-5"),
}

_MODEL_RE = re.compile(r"^w(\d+)_(\d+)([a-z]?)$", re.IGNORECASE)


def weapon_item(item_id: int) -> WeaponItem:
    """The table's row for ``item_id``; MeteorError if there is none."""
    try:
        return WEAPONS[item_id]
    except KeyError:
        raise MeteorError(f"no weapon item {item_id} in the weapon table") from None


def item_for_model(model: str) -> Optional[Tuple[WeaponItem, int]]:
    """(item, weapon pose) whose models include ``model`` (any letter case), or None; like
    the remake's ``GetWeaponCode`` (GameData.cs about 494-505), the first row naming it."""
    low = model.lower()
    for it in WEAPONS.values():
        for pose in (0, 1, 2):
            if low in [m.lower() for m in it.models(pose) if m]:
                return it, pose
    return None


def model_type(model: str) -> Optional[int]:
    """The weapon type a model name's prefix says (``w7_15`` -> 7), or None."""
    m = _MODEL_RE.match(model)
    return int(m.group(1)) if m and int(m.group(1)) in WEAPON_TYPES else None


def own_weapon(character: int) -> Optional[WeaponItem]:
    """The weapon item character model ``character`` holds in the remake's scripts, or None."""
    hit = CHARACTER_WEAPONS.get(character)
    return None if hit is None else WEAPONS[hit[0]]
