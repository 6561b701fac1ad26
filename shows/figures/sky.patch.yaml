# yaml-language-server: $schema=../../docs/schema/patch.schema.json
#
# Sky's patch: which DMX512 channels carry which joint's setpoint when
# `skyshow run --output artnet:HOST` or `--output sacn` drives the figure
# over a show-control network (docs/HARDWARE.md).
#
# One 16-bit channel per joint (coarse byte at the address, fine byte after
# it: 0.1 milliradian steps over a 6 rad range), in the figure file's order,
# all on universe 1: 78 of its 512 slots. DMX 0 and 65535 stand for the
# joint's min_rad and max_rad unless a channel says otherwise (its range
# must cover the joint's limits). This layout is ours: wire the valve
# controllers to match it, or change the addresses to match them.

universe: 1
channels:
  # left arm
  l_shoulder_flex: {address: 1}
  l_shoulder_abduct: {address: 3}
  l_shoulder_rotate: {address: 5}
  l_elbow_flex: {address: 7}
  l_forearm_roll: {address: 9}
  l_wrist_flex: {address: 11}
  l_wrist_deviate: {address: 13}
  # left fingers
  l_thumb: {address: 15}
  l_index: {address: 17}
  l_middle: {address: 19}
  l_ring: {address: 21}
  l_pinky: {address: 23}
  # right arm
  r_shoulder_flex: {address: 25}
  r_shoulder_abduct: {address: 27}
  r_shoulder_rotate: {address: 29}
  r_elbow_flex: {address: 31}
  r_forearm_roll: {address: 33}
  r_wrist_flex: {address: 35}
  r_wrist_deviate: {address: 37}
  # right fingers
  r_thumb: {address: 39}
  r_index: {address: 41}
  r_middle: {address: 43}
  r_ring: {address: 45}
  r_pinky: {address: 47}
  # pelvis
  pelvis_turn: {address: 49}
  pelvis_tilt: {address: 51}
  # torso
  torso_twist: {address: 53}
  torso_bend: {address: 55}
  torso_lean: {address: 57}
  # shoulders
  l_shrug: {address: 59}
  r_shrug: {address: 61}
  # neck
  neck_nod: {address: 63}
  neck_turn: {address: 65}
  neck_tilt: {address: 67}
  # eyes
  eye_pan: {address: 69}
  # face
  eyelids: {address: 71}
  brows: {address: 73}
  jaw: {address: 75}
  mouth_corners: {address: 77}
