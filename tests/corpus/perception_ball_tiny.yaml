about: 'issue 12 #13: ball_diameter_m: 1e-300 made every ball invisible'
edit:
- file: shows/perception.yaml
  replace: 'ball_diameter_m: 0.07'
  with: 'ball_diameter_m: 1e-300'
load: perception
path: shows/perception.yaml
expect:
  file: shows/perception.yaml
  at: 'ball_diameter_m: 1e-300'
  message: '`ball_diameter_m` must be from 0.02 to 0.5 m, got 1e-300'
  any_col: true
