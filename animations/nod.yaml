# yaml-language-server: $schema=../docs/schema/animation.schema.json
# A small nod (docs/TUTORIAL.md).
duration_s: 0.8
mode: relative
tracks:
  neck_nod: [{t_s: 0.0, value_rad: 0.0}, {t_s: 0.3, value_rad: 0.2, ease: in_out}, {t_s: 0.8, value_rad: 0.0, ease: in_out}]
