about: 'issue 12 #15: steps: 1000000000 made check enumerate every posture'
edit:
- file: shows/figures/sky.yaml
  replace: 'steps: 10, joints: {l_shoulder_flex: 0.35'
  with: 'steps: 1000000000, joints: {l_shoulder_flex: 0.35'
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: 'steps: 1000000000'
  message: calibration axis `reach` needs from 2 to 100 steps, got 1000000000
  any_col: true
