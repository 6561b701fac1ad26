about: a scenario throw at NaN
edit:
- file: shows/scenarios/catch_miss.yaml
  replace: 'x_m: 0.49'
  with: 'x_m: .nan'
load: scenario
path: shows/scenarios/catch_miss.yaml
expect:
  file: shows/scenarios/catch_miss.yaml
  at: 'x_m: .nan'
  message: must be a finite number, got NaN
  any_col: true
