about: a figure error is reported through the show with the figure file's place
edit:
- file: shows/figures/sky.yaml
  replace: 'hand_speed_max_mps: 5.0'
  with: 'hand_speed_max_mps: -5'
expect:
  file: shows/figures/sky.yaml
  at: 'hand_speed_max_mps: -5'
  message: '`hand_speed_max_mps` must be more than 0'
  any_col: true
