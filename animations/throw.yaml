# yaml-language-server: $schema=../docs/schema/animation.schema.json
# The throw (paper II-F): an underhand forward arc of the shoulder, elbow and
# wrist that accelerates to top speed and stops abruptly while the fingers
# open; the palm faces the way it moves, so the ball leaves it as the hand
# brakes.
duration_s: 0.75
tracks:
  l_shoulder_flex:   [{t_s: 0.0, value_rad: -0.35}, {t_s: 0.42, value_rad: 0.75, ease: in}, {t_s: 0.75, value_rad: 0.75}]
  l_shoulder_abduct: [{t_s: 0.0, value_rad: 0.15}, {t_s: 0.75, value_rad: 0.15}]
  l_elbow_flex:      [{t_s: 0.0, value_rad: 0.15}, {t_s: 0.42, value_rad: 0.45, ease: in}, {t_s: 0.75, value_rad: 0.45}]
  l_wrist_flex:      [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.42, value_rad: -0.2, ease: in}, {t_s: 0.75, value_rad: -0.2}]
  l_thumb: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.25, value_rad: 1.4}, {t_s: 0.35, value_rad: 0.2}]
  l_index: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.25, value_rad: 1.4}, {t_s: 0.35, value_rad: 0.2}]
  l_middle: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.25, value_rad: 1.4}, {t_s: 0.35, value_rad: 0.2}]
  l_ring: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.25, value_rad: 1.4}, {t_s: 0.35, value_rad: 0.2}]
  l_pinky: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.25, value_rad: 1.4}, {t_s: 0.35, value_rad: 0.2}]
