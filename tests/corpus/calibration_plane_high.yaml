about: a catching plane 40 m up
edit:
- file: shows/calibration.yaml
  replace: 'plane_z_m: 1.7325475240638608

    lambda'
  with: 'plane_z_m: 40

    lambda'
load: calibration
path: shows/calibration.yaml
expect:
  file: shows/calibration.yaml
  at: 'plane_z_m: 40'
  message: '`plane_z_m` must be from 0 to 5 m, got 40'
  any_col: true
