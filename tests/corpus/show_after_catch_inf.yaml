about: 'issue 12 #13: after_catch_s infinite'
edit:
- file: shows/catch.yaml
  replace: '{after_catch_s: 0.0, to: settle}'
  with: '{after_catch_s: -.inf, to: settle}'
expect:
  file: shows/catch.yaml
  at: 'after_catch_s: -.inf'
  message: must be a finite number, got -inf
  any_col: true
