about: a neck 40 km away
edit:
- file: shows/figures/sky.yaml
  replace: 'neck_m: [0.02, 0.0, 2.10]'
  with: 'neck_m: [0.02, 0.0, 40000.0]'
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: neck_m
  message: '`head.neck_m[2]` must be from -5 to 5 m, got 40000'
  any_col: true
