about: a joint limit of 1e9 rad
edit:
- file: shows/figures/sky.yaml
  replace: 'min_rad: -0.70, max_rad: 2.60'
  with: 'min_rad: -0.70, max_rad: 1e9'
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: 'max_rad: 1e9'
  message: '`joints[0].max_rad` must be from'
  any_col: true
