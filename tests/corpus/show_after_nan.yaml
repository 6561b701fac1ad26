about: 'issue 12 #13: after_s NaN: the state never left'
edit:
- file: shows/catch.yaml
  replace: '{after_s: 0.6, to: wait}'
  with: '{after_s: .nan, to: wait}'
expect:
  file: shows/catch.yaml
  at: 'after_s: .nan'
  message: must be a finite number, got NaN
  any_col: true
