# yaml-language-server: $schema=../docs/schema/animation.schema.json
# From the catch to the throwing position: the arm straight, down and back,
# the wrist cocked back, the fingers holding the ball (paper II-D, the
# transition state).
duration_s: 0.8
blend_s: 0.3
tracks:
  l_shoulder_flex:   [{t_s: 0.0, value_rad: -0.6}, {t_s: 0.8, value_rad: -0.6}]
  l_shoulder_abduct: [{t_s: 0.0, value_rad: 0.15}, {t_s: 0.8, value_rad: 0.15}]
  l_elbow_flex:      [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.8, value_rad: 0.0}]
  l_wrist_flex:      [{t_s: 0.0, value_rad: -0.8}, {t_s: 0.8, value_rad: -0.8}]
  left_fingers: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.8, value_rad: 1.4}]
