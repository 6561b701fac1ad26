about: a keyframe value NaN
edit:
- file: animations/shrug.yaml
  replace: '{t_s: 0.35, value_rad: 0.35, ease: out}'
  with: '{t_s: 0.35, value_rad: .nan, ease: out}'
expect:
  file: animations/shrug.yaml
  at: 'value_rad: .nan'
  message: must be a finite number, got NaN
  any_col: true
