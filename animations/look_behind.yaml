# yaml-language-server: $schema=../docs/schema/animation.schema.json
# The ball went behind the figure: it looks back toward the floor (paper II-G-2).
duration_s: 2.2
blend_s: 0.3
tracks:
  neck_turn: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.6, value_rad: 1.2, ease: in_out}, {t_s: 1.6, value_rad: 1.2}, {t_s: 2.2, value_rad: 0.0, ease: in_out}]
  neck_nod: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.6, value_rad: 0.5, ease: in_out}, {t_s: 1.6, value_rad: 0.5}, {t_s: 2.2, value_rad: 0.0, ease: in_out}]
  torso_twist: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.8, value_rad: 0.3, ease: in_out}, {t_s: 1.6, value_rad: 0.3}, {t_s: 2.2, value_rad: 0.0, ease: in_out}]
  eye_pan: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.6, value_rad: 0.5}, {t_s: 1.6, value_rad: 0.5}, {t_s: 2.2, value_rad: 0.0}]
