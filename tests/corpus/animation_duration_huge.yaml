about: an animation of 1e9 s
edit:
- file: animations/shrug.yaml
  replace: 'duration_s: 1.4'
  with: 'duration_s: 1e9'
expect:
  file: animations/shrug.yaml
  at: 'duration_s: 1e9'
  message: duration_s must be more than 0 and at most 600 s
  any_col: true
