about: 'issue 12 #12: `to: []` passed check and panicked when it fired'
edit:
- file: shows/catch.yaml
  replace: '{after_s: 0.6, to: wait}'
  with: '{after_s: 0.6, to: []}'
expect:
  file: shows/catch.yaml
  at: 'to: []'
  message: '`to: []` names no state'
  any_col: true
