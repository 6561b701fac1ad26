# yaml-language-server: $schema=../docs/schema/animation.schema.json
# Shaking the head after a miss (paper II-G-2); relative to where it looked.
duration_s: 1.6
mode: relative
blend_s: 0.1
tracks:
  neck_turn: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.25, value_rad: 0.3, ease: in_out}, {t_s: 0.55, value_rad: -0.3, ease: in_out}, {t_s: 0.85, value_rad: 0.3, ease: in_out}, {t_s: 1.15, value_rad: -0.3, ease: in_out}, {t_s: 1.6, value_rad: 0.0, ease: in_out}]
  neck_nod: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.3, value_rad: 0.15}, {t_s: 1.3, value_rad: 0.15}, {t_s: 1.6, value_rad: 0.0}]
