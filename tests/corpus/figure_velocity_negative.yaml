about: a negative velocity limit
edit:
- file: shows/figures/sky.yaml
  replace: 'max_velocity_rad_s: 3.0'
  with: 'max_velocity_rad_s: -3.0'
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: 'max_velocity_rad_s: -3.0'
  message: '`joints[0].max_velocity_rad_s` must be more than 0 and at most 50 rad/s, got -3'
  any_col: true
