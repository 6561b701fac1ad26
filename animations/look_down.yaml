# yaml-language-server: $schema=../docs/schema/animation.schema.json
# Looking down at the dropped ball (paper II-G-2).
duration_s: 1.8
blend_s: 0.2
tracks:
  neck_nod: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.5, value_rad: 0.7, ease: in_out}, {t_s: 1.3, value_rad: 0.7}, {t_s: 1.8, value_rad: 0.0, ease: in_out}]
  eye_pan: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.5, value_rad: 0.1}, {t_s: 1.8, value_rad: 0.0}]
  eyelids: [{t_s: 0.0, value_rad: 0.2}, {t_s: 0.5, value_rad: 0.5}, {t_s: 1.3, value_rad: 0.5}, {t_s: 1.8, value_rad: 0.2}]
