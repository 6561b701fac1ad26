about: a joint name with a quote and a newline escape
edit:
- file: shows/figures/sky.yaml
  replace: '{name: l_shoulder_flex,'
  with: '{name: "l_shoulder\"flex\n",'
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: 'name: "l_shoulder'
  message: joint name
  any_col: true
