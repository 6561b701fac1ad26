# yaml-language-server: $schema=../docs/schema/animation.schema.json
# The throw (paper II-F): from the throwing position (arm back, wrist cocked)
# the shoulder, elbow and wrist all swing forward together, accelerating to
# their top speeds (about 3.9 m/s at the palm); the fingers open just before
# the arm stops abruptly, and the ball leaves the palm as it brakes, forward
# and up at about 35-40 degrees. Played at full speed it reaches a guest
# about 2.5 m away; the catch show plays it slower for a nearer guest.
duration_s: 0.6
tracks:
  l_shoulder_flex:   [{t_s: 0.0, value_rad: -0.6}, {t_s: 0.3, value_rad: 0.6, ease: in}, {t_s: 0.6, value_rad: 0.6}]
  l_shoulder_abduct: [{t_s: 0.0, value_rad: 0.15}, {t_s: 0.6, value_rad: 0.15}]
  l_elbow_flex:      [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.3, value_rad: 0.8, ease: in}, {t_s: 0.6, value_rad: 0.8}]
  l_wrist_flex:      [{t_s: 0.0, value_rad: -0.8}, {t_s: 0.3, value_rad: 0.4, ease: in}, {t_s: 0.6, value_rad: 0.4}]
  left_fingers: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.19, value_rad: 1.4}, {t_s: 0.29, value_rad: 0.2}]
