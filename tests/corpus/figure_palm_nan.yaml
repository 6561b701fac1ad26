about: 'issue 12 #13: NaN in palm_m passed'
edit:
- file: shows/figures/sky.yaml
  replace: 'palm_m: [0.0, 0.0, -0.08]'
  with: 'palm_m: [.nan, 0.0, -0.08]'
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: 'palm_m: [.nan'
  message: '`left_arm.palm_m[0]` must be a finite number, got NaN'
  any_col: true
