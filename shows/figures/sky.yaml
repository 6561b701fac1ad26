# yaml-language-server: $schema=../../docs/schema/figure.schema.json
#
# Sky, a Walt Disney Imagineering A100 Audio-Animatronics figure (Kober,
# Glisson, Mistry 2012, section II-A): 39 degrees of freedom, 38 of them
# hydraulic, standing on a 60 cm base, joint position setpoints at 30 Hz,
# valve loops at 1 kHz, top hand speed about 1.5 m/s.
#
# The A100's joint list and limits are not published. The names, ranges and
# rates below are ours: a human-sized figure whose left arm reaches a top hand
# speed of about 1.5 m/s (docs/FIGURE.md explains each choice).
#
# World frame: metres, z up, origin on the floor under the figure's base,
# +x toward the guest, +y to the figure's left.

name: Sky
model: A100
base_height_m: 0.60
control_rate_hz: 30
servo:
  inner_rate_hz: 1000
  # Time constant of the valve loop's position tracking.
  lag_s: 0.030
# The safety envelope's cap on the palm's speed. The throwing arc, with
# every pitch joint swinging the same way, reaches about 3.9 m/s: the paper's
# 2.5 m throw needs it (docs/FIGURE.md).
hand_speed_max_mps: 5.0
# The palm's top speed when the IK positions it for a catch: the paper's
# figure moves its hand at about 1.5 m/s (II-A).
positioning_speed_mps: 1.5

joints:
  # Left arm: the catching arm (7).
  - {name: l_shoulder_flex,   group: left_arm, min_rad: -0.70, max_rad: 2.60, max_velocity_rad_s: 3.0, max_accel_rad_s2: 40.0, rest_rad: 0.05}
  - {name: l_shoulder_abduct, group: left_arm, min_rad: -0.30, max_rad: 1.60, max_velocity_rad_s: 2.4, max_accel_rad_s2: 20.0, rest_rad: 0.10}
  - {name: l_shoulder_rotate, group: left_arm, min_rad: -1.20, max_rad: 1.20, max_velocity_rad_s: 2.4, max_accel_rad_s2: 20.0, rest_rad: 0.00}
  - {name: l_elbow_flex,      group: left_arm, min_rad: 0.00,  max_rad: 2.30, max_velocity_rad_s: 5.0, max_accel_rad_s2: 60.0, rest_rad: 0.25}
  - {name: l_forearm_roll,    group: left_arm, min_rad: -1.40, max_rad: 1.40, max_velocity_rad_s: 4.0, max_accel_rad_s2: 40.0, rest_rad: 0.00}
  - {name: l_wrist_flex,      group: left_arm, min_rad: -0.90, max_rad: 0.90, max_velocity_rad_s: 8.0, max_accel_rad_s2: 100.0, rest_rad: 0.00}
  - {name: l_wrist_deviate,   group: left_arm, min_rad: -0.40, max_rad: 0.50, max_velocity_rad_s: 4.0, max_accel_rad_s2: 40.0, rest_rad: 0.00}
  # Left fingers: one curl each, about 90 degrees (5).
  - {name: l_thumb,  group: left_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  - {name: l_index,  group: left_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  - {name: l_middle, group: left_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  - {name: l_ring,   group: left_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  - {name: l_pinky,  group: left_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  # Right arm (7) and fingers (5): gestures only.
  - {name: r_shoulder_flex,   group: right_arm, min_rad: -0.70, max_rad: 2.60, max_velocity_rad_s: 2.0, max_accel_rad_s2: 14.0, rest_rad: 0.05}
  - {name: r_shoulder_abduct, group: right_arm, min_rad: -0.30, max_rad: 1.60, max_velocity_rad_s: 2.0, max_accel_rad_s2: 14.0, rest_rad: 0.10}
  - {name: r_shoulder_rotate, group: right_arm, min_rad: -1.20, max_rad: 1.20, max_velocity_rad_s: 2.2, max_accel_rad_s2: 16.0, rest_rad: 0.00}
  - {name: r_elbow_flex,      group: right_arm, min_rad: 0.00,  max_rad: 2.30, max_velocity_rad_s: 2.4, max_accel_rad_s2: 18.0, rest_rad: 0.25}
  - {name: r_forearm_roll,    group: right_arm, min_rad: -1.40, max_rad: 1.40, max_velocity_rad_s: 3.0, max_accel_rad_s2: 22.0, rest_rad: 0.00}
  - {name: r_wrist_flex,      group: right_arm, min_rad: -0.90, max_rad: 0.90, max_velocity_rad_s: 3.0, max_accel_rad_s2: 22.0, rest_rad: 0.00}
  - {name: r_wrist_deviate,   group: right_arm, min_rad: -0.40, max_rad: 0.50, max_velocity_rad_s: 3.0, max_accel_rad_s2: 22.0, rest_rad: 0.00}
  - {name: r_thumb,  group: right_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  - {name: r_index,  group: right_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  - {name: r_middle, group: right_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  - {name: r_ring,   group: right_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  - {name: r_pinky,  group: right_fingers, min_rad: 0.0, max_rad: 1.57, max_velocity_rad_s: 8.0, max_accel_rad_s2: 120.0, rest_rad: 0.30}
  # Pelvis and torso: turning toward the guest, bending, the optional twist.
  - {name: pelvis_turn,  group: pelvis, min_rad: -0.60, max_rad: 0.60, max_velocity_rad_s: 0.8, max_accel_rad_s2: 3.0, rest_rad: 0.0}
  - {name: pelvis_tilt,  group: pelvis, min_rad: -0.20, max_rad: 0.20, max_velocity_rad_s: 0.5, max_accel_rad_s2: 3.0, rest_rad: 0.0}
  - {name: torso_twist,  group: torso,  min_rad: -0.50, max_rad: 0.50, max_velocity_rad_s: 1.0, max_accel_rad_s2: 4.0, rest_rad: 0.0}
  - {name: torso_bend,   group: torso,  min_rad: -0.20, max_rad: 0.45, max_velocity_rad_s: 0.8, max_accel_rad_s2: 4.0, rest_rad: 0.0}
  - {name: torso_lean,   group: torso,  min_rad: -0.25, max_rad: 0.25, max_velocity_rad_s: 0.8, max_accel_rad_s2: 4.0, rest_rad: 0.0}
  # Shoulder shrugs (2).
  - {name: l_shrug, group: shoulders, min_rad: 0.0, max_rad: 0.40, max_velocity_rad_s: 2.0, max_accel_rad_s2: 20.0, rest_rad: 0.0}
  - {name: r_shrug, group: shoulders, min_rad: 0.0, max_rad: 0.40, max_velocity_rad_s: 2.0, max_accel_rad_s2: 20.0, rest_rad: 0.0}
  # Neck: nod (positive looks down), turn (positive looks left), tilt.
  - {name: neck_nod,  group: neck, min_rad: -0.50, max_rad: 0.80, max_velocity_rad_s: 2.5, max_accel_rad_s2: 20.0, rest_rad: 0.0}
  - {name: neck_turn, group: neck, min_rad: -1.30, max_rad: 1.30, max_velocity_rad_s: 3.0, max_accel_rad_s2: 20.0, rest_rad: 0.0}
  - {name: neck_tilt, group: neck, min_rad: -0.35, max_rad: 0.35, max_velocity_rad_s: 1.5, max_accel_rad_s2: 10.0, rest_rad: 0.0}
  # Eyes: the eyes' only degree of freedom is pan (paper II-G-1).
  - {name: eye_pan, group: eyes, min_rad: -0.60, max_rad: 0.60, max_velocity_rad_s: 8.0, max_accel_rad_s2: 200.0, rest_rad: 0.0}
  # Face.
  - {name: eyelids,  group: face, min_rad: 0.0, max_rad: 1.0, max_velocity_rad_s: 10.0, max_accel_rad_s2: 300.0, rest_rad: 0.2, actuator: electric}
  - {name: brows,    group: face, min_rad: -0.3, max_rad: 0.3, max_velocity_rad_s: 3.0, max_accel_rad_s2: 40.0, rest_rad: 0.0}
  - {name: jaw,      group: face, min_rad: 0.0, max_rad: 0.35, max_velocity_rad_s: 3.0, max_accel_rad_s2: 40.0, rest_rad: 0.0}
  - {name: mouth_corners, group: face, min_rad: -0.3, max_rad: 0.3, max_velocity_rad_s: 2.0, max_accel_rad_s2: 30.0, rest_rad: 0.0}

# Named poses: joint angles (joints not listed keep their rest value), or a
# hand target on the catching plane (`hand_x_m`, `hand_y_m`, world frame).
# Scripts take them with `pose(name)`, animations with `{t_s, pose: name}`.
poses:
  # The hand held out toward the guest on the catching plane, to show the ball.
  show_ball: {hand_x_m: 0.5, hand_y_m: 0.2}
  # Ready to catch: forearm forward, palm up, at about elbow height.
  ready:
    l_shoulder_flex: 0.55
    l_shoulder_abduct: 0.20
    l_elbow_flex: 1.05
    l_forearm_roll: 0.0
    l_wrist_flex: -0.15
    l_thumb: 0.10
    l_index: 0.10
    l_middle: 0.10
    l_ring: 0.10
    l_pinky: 0.10

# The left arm's kinematic chain, from the body's root to the palm. Each link
# is a translation (in the parent link's frame, at zero angle) followed by a
# rotation about `axis` by the joint's angle. The arm hangs down along -z at
# zero; with the elbow bent 90 degrees the forearm points to +x, palm up.
left_arm:
  root_m: [0.0, 0.0, 1.55]
  links:
    - {joint: pelvis_turn,       offset_m: [0.0, 0.0, 0.0],   axis: [0, 0, 1]}
    - {joint: torso_twist,       offset_m: [0.0, 0.0, 0.20],  axis: [0, 0, 1]}
    - {joint: l_shoulder_flex,   offset_m: [0.0, 0.19, 0.23], axis: [0, -1, 0]}
    - {joint: l_shoulder_abduct, offset_m: [0.0, 0.0, 0.0],   axis: [1, 0, 0]}
    - {joint: l_shoulder_rotate, offset_m: [0.0, 0.0, 0.0],   axis: [0, 0, -1]}
    - {joint: l_elbow_flex,      offset_m: [0.0, 0.0, -0.30], axis: [0, -1, 0]}
    - {joint: l_forearm_roll,    offset_m: [0.0, 0.0, 0.0],   axis: [0, 0, -1]}
    - {joint: l_wrist_flex,      offset_m: [0.0, 0.0, -0.26], axis: [0, -1, 0]}
    - {joint: l_wrist_deviate,   offset_m: [0.0, 0.0, 0.0],   axis: [1, 0, 0]}
  # From the wrist to the palm's centre, and the palm's normal (the way it
  # faces) and width direction, in the last link's frame.
  palm_m: [0.0, 0.0, -0.08]
  palm_normal: [1, 0, 0]
  palm_width_axis: [0, 1, 0]

hand:
  palm_size_m: 0.10
  # The foam rim: a strip this wide past the palm's edge, its crest in the
  # middle. A ball landing with its centre outside the crest (and not
  # carried inward) tips over it and rolls off unless the fingers trap it.
  rim_m: 0.015
  fingers: [l_thumb, l_index, l_middle, l_ring, l_pinky]
  # Fingers closed at least this fraction of their travel hold a ball.
  grip_fraction: 0.55
  # Fingers closed past this fraction when the ball arrives are in its way.
  block_fraction: 0.85
  # The foam rim's height (an estimate from the paper's Fig. 3). It makes
  # the palm a shallow cup (II-A): a 7 cm ball resting against a 1.5 cm rim
  # stays while the sideways pull on it (the hand's acceleration and gravity
  # along a tilted palm) is at most 1.44 times the palm's push.
  rim_height_m: 0.015
  # Relative speed along the palm's normal above which a ball bounces off.
  bounce_speed_mps: 6.0
  # Normal speed kept by a ball bouncing off the foam.
  restitution: 0.35

# Where the head sits (for gaze): the neck pivot and the eyes in front of it.
head:
  neck_m: [0.02, 0.0, 2.10]
  eyes_m: [0.11, 0.0, 2.20]

# The horizontal plane the figure catches on (paper II-C) until a
# calibration file says otherwise: `skyshow calibrate` finds the height with
# the most coverage.
catch_plane_z_m: 1.70

# The inverse kinematics the engine uses: `linear` (the paper's one linear
# model, II-E-1) or `local` (locally weighted linear models, the default).
ik: local

# Which DMX channels carry which joint when the figure is driven over
# Art-Net or sACN (`--output artnet:HOST`, docs/HARDWARE.md); `--patch`
# overrides it.
patch: sky.patch.yaml

# The predetermined calibration trajectory (paper II-E-1): with a ball on
# the open palm, the arm steps through a grid of postures, each the `pose`
# plus, per axis, a value between `from` and `to` times the axis's joint
# offsets (rad). It spans the catching area on the plane and a little above
# and below it. At each posture the figure holds still for `settle_s`, then
# the camera watches the ball for `measure_s`. The offsets keep the palm
# facing up (at most 28 degrees from level over the grid): the forearm roll
# undoes the tilt the abduction gives, the wrist the reach's; the IK learns
# positions only, so the postures it learns from are the ones it catches
# with (a palm tilted 60-80 degrees, as an earlier plan had at the corners,
# cannot hold a ball).
calibration:
  pose: ready
  settle_s: 0.30
  measure_s: 0.10
  axes:
    - {name: reach,  from: -1.8, to: 1.6, steps: 10, joints: {l_shoulder_flex: 0.35, l_elbow_flex: -0.55, l_wrist_flex: 0.10}}
    - {name: side,   from: -1.0, to: 2.0, steps: 10, joints: {l_shoulder_abduct: 0.45, l_forearm_roll: -0.40}}
    - {name: height, from: -1.0, to: 1.0, steps: 3, joints: {l_shoulder_flex: 0.12, l_elbow_flex: 0.15, l_wrist_flex: -0.27}}
