about: 'issue 12 #13: a calibration plane_z_m NaN'
edit:
- file: shows/calibration.yaml
  replace: 'plane_z_m: 1.7325475240638608

    lambda'
  with: 'plane_z_m: .nan

    lambda'
load: calibration
path: shows/calibration.yaml
expect:
  file: shows/calibration.yaml
  at: 'plane_z_m: .nan'
  message: '`plane_z_m` must be a finite number, got NaN'
  any_col: true
