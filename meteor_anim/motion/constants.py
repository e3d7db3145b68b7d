"""The game's motion constants, in one place (game units, seconds; native space, Z up).

Source: the Unity remake (``GameData.cs`` ``CombatData``; ``MeteorUnit.cs`` = MU,
``MeteorController.cs`` = MC, ``MeteorBehaviour.cs`` = MB, ``ResLoader/PoseStatus.cs`` = P,
``ResLoader/ActionInterrupt.cs`` = AI for the pose numbers; line numbers approximate, at the
remake's HEAD), summarised in the project's game-behaviour notes, sections 6 and 7.  Look a
value up here; don't copy it.  The rules that use them are :mod:`meteor_anim.motion.rules`.
"""
from __future__ import annotations

import math

# character controller (MeteorUnit: charController.*)
RADIUS = 8.0
HEIGHT = 32.0
STEP_OFFSET = 6.8
SLOPE_LIMIT_DEG = 45.0
SKIN_WIDTH = 0.08

# gravity and jumps (CombatData)
GRAVITY = 1000.0             # gGravity, units/s^2, applied after the move
SPEED_MAX = 500.0            # SpeedMax: clamps the falling speed (MU ~932-933) and added world
                             # velocity (AddWorldVelocity, MU ~1764); nothing else
GROUND_HOLD = 100.0          # gOnGroundCheck: on the ground vertical speed is held at -100
JUMP_HEIGHT = 68.0           # JumpLimit
JUMP_SPEED = math.sqrt(2.0 * GRAVITY * JUMP_HEIGHT)   # 368.78...: the full jump's take-off
JUMP_FORWARD = 180.0         # JumpVelocityForward
JUMP_OTHER = 100.0           # JumpVelocityOther
MOVE_SPEED = 1000.0          # Attr.Speed: a character's move speed (MeteorUnit.MoveSpeed)
MOVE_FORWARD = 0.135         # on the ground, forward: 135 units/s at MoveSpeed 1000
MOVE_OTHER = 0.045           # on the ground, back and sideways: 45 units/s
MOVE_AIR = 0.035             # a standing jump's one adjustment in the air: 35 units/s any way

# friction (MeteorUnit.ProcessFriction)
FRICTION = 3000.0            # groundFriction, units/s^2 on each horizontal axis
FRICTION_RAY_ONLY = 0.9      # on the ground by the probe only
FRICTION_WALL_AIR = 0.3      # in the air against a wall
IGNORE_XZ_FACTOR = 0.3       # IgnoreXZVelocity poses scale horizontal speed

# grounded probe (MeteorUnit.UpdateFlags: SphereCast from 2 up, radius 0.5)
PROBE_RADIUS = 0.5
PROBE_RISE = 2.0
PROBE_GROUND = 4.0           # a hit within 4: on the ground (MoveOnGroundEx)
PROBE_FLOATING = 8.0         # 8 or more (or no hit): floating
PROBE_LENGTH = 8.0           # how far this project looks (only <= 4 and >= 8 matter)

# wall runs (CombatData, MeteorController.UpdateMoveInput)
CLIMB_MIN_RISE = 100.0       # rising faster than this to start
CLIMB_MIN_JUMP_TIME = 0.15   # JumpTimeLimit
CLIMB_BOOST = 800.0          # ClimbingSpeedY, units/s^2 up while the stick is held
CLIMB_BOOST_TIME = 2.0       # ClimbLimit
CLIMB_SPEED_MAX = 180.0      # ClimbLimitMax: upward speed and each horizontal axis
CLIMB_SIDE_ACCEL = 1250.0    # ClimbingSpeed: sideways push while running along the wall
CLIMB_FALL_SPEED = -30.0     # yClimbEndLimit
CLIMB_FALL_TIME = 0.5        # ClimbFallLimit
CLIMB_RAY_ANGLE_DEG = 15.0
CLIMB_RAY_LENGTH = RADIUS + 5.0
JUMP2_VELOCITY = 100.0       # Jump2Velocity (GD ~581): the kicks off a wall
WALL_KICK_SIDE = JUMP2_VELOCITY
#: the mid-jump kick's upward speed, CalcVelocity(Jump2Velocity) = sqrt(2 g 100) = 447.2 (MU ~1447):
#: only ProcessJump2's kick off a wall near a rising jump (MU ~1426-1459), not a wall run's
WALL_KICK_UP = math.sqrt(2.0 * GRAVITY * JUMP2_VELOCITY)
KICK_RAY_ANGLE_DEG = 45.0    # ProcessJump2's three rays: -45, 0, +45 degrees about the front (MU ~1433)
KICK_RAY_LENGTH = RADIUS + 5.0

# the poses the controller's rules name (CommonAction, AI ~36-150)
POSE_IDLE = 0
POSE_JUMP = 151              # Jump: a standing or forward jump (MB Jump ~70-86)
POSE_JUMP_RIGHT = 153
POSE_JUMP_LEFT = 155
POSE_JUMP_BACK = 157         # also the kick off a wall in front (MU ~1417, 1455, 1471)
POSE_WALL_RIGHT_JUMP = 159   # the kick from ClimbLeft, or off a wall at the front right
POSE_WALL_LEFT_JUMP = 160    # the kick from ClimbRight, or off a wall at the front left
POSE_JUMP_FALL_ON_GROUND = 180
# climb poses picked by the three rays (MU ~1618-1632): the left ray nearest -> ClimbRight
POSE_CLIMB_UP = 161
POSE_CLIMB_LEFT = 162        # ClimbLeft: pushed to the character's left (MC ~1800-1801)
POSE_CLIMB_RIGHT = 163       # ClimbRight: pushed to the character's right (MC ~1798-1799)
#: ActionManager.Jump (P ~183-193): in these IsOnGround() is false (MU ~590-593)
JUMP_POSES = frozenset({151, 153, 155, 157, 159, 160})
#: the jump key kicks off a nearby wall while rising in these (MB ~341-347: Jump..WallLeftJump)
KICK_FROM_POSES = frozenset(range(151, 161))
#: onDefence (P ~153-166): DartDefence..HammerDefence, DefenceHitStart..End, ZhihuDefence..
#: RendaoDefence, 490-500, 513-519; a locked target is not faced when leaving them (P ~748)
DEFENCE_POSES = frozenset(set(range(11, 20)) | set(range(40, 89)) | set(range(480, 483))
                          | set(range(490, 501)) | set(range(513, 520)))
#: onhurt (P ~169-176): HitStart..HitEnd
HURT_POSES = frozenset(range(90, 122))

# facing (MeteorUnit, GameBattleEx)
RUN_FACE_MIN_DISTANCE = 20.0
