about: a relative keyframe of 100 rad
edit:
- file: animations/nod.yaml
  replace: '{t_s: 0.3, value_rad: 0.2, ease: in_out}'
  with: '{t_s: 0.3, value_rad: 100, ease: in_out}'
load: animation
path: animations/nod.yaml
expect:
  file: animations/nod.yaml
  at: 'value_rad: 100'
  message: an offset of 100 rad is more than the joint's whole range
  any_col: true
