about: 'issue 12 #13: an infinite offset_m passed'
edit:
- file: shows/figures/sky.yaml
  replace: 'offset_m: [0.0, 0.19, 0.23]'
  with: 'offset_m: [.inf, 0.19, 0.23]'
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: 'offset_m: [.inf'
  message: must be a finite number, got inf
  any_col: true
