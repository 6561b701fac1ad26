about: 'issue 12 #13: a calibration axis with from: .nan made calibrate write 912 NaN'
edit:
- file: shows/figures/sky.yaml
  replace: 'from: -1.8'
  with: 'from: .nan'
load: figure
path: shows/figures/sky.yaml
expect:
  file: shows/figures/sky.yaml
  at: 'from: .nan'
  message: '`calibration.axes[0].from` must be a finite number, got NaN'
  any_col: true
