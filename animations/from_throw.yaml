# yaml-language-server: $schema=../docs/schema/animation.schema.json
# Back from the throw to the ready pose (paper II-D, the transition back).
duration_s: 0.9
# The arm ends in the figure file's named pose `ready`.
tracks:
  l_shoulder_flex:   [{t_s: 0.0, value_rad: 0.6}, {t_s: 0.9, pose: ready, ease: in_out}]
  l_shoulder_abduct: [{t_s: 0.0, value_rad: 0.15}, {t_s: 0.9, pose: ready, ease: in_out}]
  l_elbow_flex:      [{t_s: 0.0, value_rad: 0.8}, {t_s: 0.9, pose: ready, ease: in_out}]
  l_wrist_flex:      [{t_s: 0.0, value_rad: 0.4}, {t_s: 0.9, pose: ready, ease: in_out}]
  left_fingers: [{t_s: 0.0, value_rad: 0.2}, {t_s: 0.9, value_rad: 0.157}]
