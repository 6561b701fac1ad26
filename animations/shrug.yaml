# yaml-language-server: $schema=../docs/schema/animation.schema.json
# A shoulder shrug after a ball dropped below the catching plane (paper II-G-2).
duration_s: 1.4
blend_s: 0.1
tracks:
  l_shrug: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.35, value_rad: 0.35, ease: out}, {t_s: 0.9, value_rad: 0.35}, {t_s: 1.4, value_rad: 0.0, ease: in_out}]
  r_shrug: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.35, value_rad: 0.35, ease: out}, {t_s: 0.9, value_rad: 0.35}, {t_s: 1.4, value_rad: 0.0, ease: in_out}]
  r_elbow_flex: [{t_s: 0.0, value_rad: 0.25}, {t_s: 0.4, value_rad: 1.2, ease: out}, {t_s: 0.9, value_rad: 1.2}, {t_s: 1.4, value_rad: 0.25, ease: in_out}]
