about: 'hostile test: blend_s: 500 on a 1.4 s clip passed'
edit:
- file: animations/shrug.yaml
  replace: 'blend_s: 0.1'
  with: 'blend_s: 500'
expect:
  file: animations/shrug.yaml
  at: 'blend_s: 500'
  message: blend_s must be from 0 to the clip's duration (1.4 s), got 500
  any_col: true
