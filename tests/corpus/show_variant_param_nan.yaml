about: 'issue 12 #13: a variant parameter NaN'
edit:
- file: shows/catch.yaml
  replace: '      finger_lead_s: 0.0'
  with: '      finger_lead_s: .nan'
expect:
  file: shows/catch.yaml
  at: 'finger_lead_s: .nan'
  message: must be a finite number, got NaN
  any_col: true
