# yaml-language-server: $schema=../docs/schema/animation.schema.json
# The shortened juggling throw (paper II-H): straight from the catch, a quick
# upward toss with the forearm and wrist while the fingers open.
duration_s: 0.55
blend_s: 0.1
tracks:
  l_shoulder_flex: [{t_s: 0.0, value_rad: 0.45}, {t_s: 0.12, value_rad: 0.35, ease: in_out}, {t_s: 0.32, value_rad: 0.95, ease: in}, {t_s: 0.55, value_rad: 0.95}]
  l_elbow_flex:    [{t_s: 0.0, value_rad: 1.0}, {t_s: 0.12, value_rad: 0.8, ease: in_out}, {t_s: 0.32, value_rad: 0.45, ease: in}, {t_s: 0.55, value_rad: 0.45}]
  l_wrist_flex:    [{t_s: 0.0, value_rad: -0.15}, {t_s: 0.12, value_rad: -0.35}, {t_s: 0.32, value_rad: -0.2, ease: in}, {t_s: 0.55, value_rad: -0.2}]
  l_thumb:  [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.2, value_rad: 1.4}, {t_s: 0.28, value_rad: 0.2}]
  l_index:  [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.2, value_rad: 1.4}, {t_s: 0.28, value_rad: 0.2}]
  l_middle: [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.2, value_rad: 1.4}, {t_s: 0.28, value_rad: 0.2}]
  l_ring:   [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.2, value_rad: 1.4}, {t_s: 0.28, value_rad: 0.2}]
  l_pinky:  [{t_s: 0.0, value_rad: 1.4}, {t_s: 0.2, value_rad: 1.4}, {t_s: 0.28, value_rad: 0.2}]
