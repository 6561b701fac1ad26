about: 'issue 12 #15: a scenario step at at_s: 1e9'
edit:
- file: shows/scenarios/catch_miss.yaml
  replace: '{at_s: 11.5, expect: wait}'
  with: '{at_s: 1e9, expect: wait}'
load: scenario
path: shows/scenarios/catch_miss.yaml
expect:
  file: shows/scenarios/catch_miss.yaml
  at: 'at_s: 1e9'
  message: '`steps[11].at_s` must be from 0 to 3600 s, got 1e9'
  any_col: true
