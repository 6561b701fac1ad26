about: a depth window with NaN
edit:
- file: shows/perception.yaml
  replace: 'depth_far_m: 3.6'
  with: 'depth_far_m: .nan'
load: perception
path: shows/perception.yaml
expect:
  file: shows/perception.yaml
  at: 'depth_far_m: .nan'
  message: '`depth_far_m` must be a finite number, got NaN'
  any_col: true
