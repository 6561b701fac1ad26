about: 'hostile test: a finger listed twice passed'
edit:
- file: shows/figures/sky.yaml
  replace: 'fingers: ['
  with: 'fingers: [l_thumb, '
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: 'fingers: ['
  message: finger joint `l_thumb` is listed twice
  any_col: true
