about: a transition after a billion seconds
edit:
- file: shows/catch.yaml
  replace: '{after_s: 0.6, to: wait}'
  with: '{after_s: 1e9, to: wait}'
expect:
  file: shows/catch.yaml
  at: 'after_s: 1e9'
  message: after_s must be from 0 to 3600 s, got 1000000000
  any_col: true
