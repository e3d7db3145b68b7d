"""The game's motion constants, in one place (game units, seconds; native space, Z up).

Source: the Unity remake (``GameData.cs`` ``CombatData``; ``MeteorUnit.cs``), summarised in
the project's game-behaviour notes, sections 6 and 7.  Look a value up here; don't copy it.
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
SPEED_MAX = 500.0            # SpeedMax: each axis of the velocity is clamped to +-500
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
WALL_KICK_SIDE = 100.0       # Jump2Velocity
WALL_KICK_UP = 447.2

# climb poses picked by the three rays
POSE_CLIMB_UP = 161
POSE_CLIMB_RIGHT = 162
POSE_CLIMB_LEFT = 163

# facing (MeteorUnit, GameBattleEx)
RUN_FACE_MIN_DISTANCE = 20.0
