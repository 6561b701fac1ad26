# yaml-language-server: $schema=../docs/schema/animation.schema.json
# The bigger reaction after three misses in a row (shows/catch.yaml counts
# them in the var `misses_in_row_count`): both hands to the head, the torso
# sagging back, a long head shake, brows down, then back to the pose.
duration_s: 2.6
blend_s: 0.15
tracks:
  r_shoulder_flex: [{t_s: 0.0, value_rad: 0.05}, {t_s: 0.6, value_rad: 2.2, ease: out}, {t_s: 1.9, value_rad: 2.2}, {t_s: 2.6, value_rad: 0.05, ease: in_out}]
  r_elbow_flex: [{t_s: 0.0, value_rad: 0.25}, {t_s: 0.6, value_rad: 2.0, ease: out}, {t_s: 1.9, value_rad: 2.0}, {t_s: 2.6, value_rad: 0.25, ease: in_out}]
  "l_shrug, r_shrug": [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.4, value_rad: 0.38, ease: out}, {t_s: 2.0, value_rad: 0.38}, {t_s: 2.6, value_rad: 0.0, ease: in_out}]
  torso_bend: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.7, value_rad: -0.15, ease: out}, {t_s: 1.9, value_rad: -0.15}, {t_s: 2.6, value_rad: 0.0, ease: in_out}]
  neck_turn: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.5, value_rad: 0.4, ease: in_out}, {t_s: 0.9, value_rad: -0.4, ease: in_out}, {t_s: 1.3, value_rad: 0.4, ease: in_out}, {t_s: 1.7, value_rad: -0.4, ease: in_out}, {t_s: 2.2, value_rad: 0.0, ease: in_out}]
  neck_nod: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.5, value_rad: -0.3, ease: out}, {t_s: 1.9, value_rad: -0.3}, {t_s: 2.6, value_rad: 0.0, ease: in_out}]
  brows: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.3, value_rad: -0.25}, {t_s: 2.2, value_rad: -0.25}, {t_s: 2.6, value_rad: 0.0}]
