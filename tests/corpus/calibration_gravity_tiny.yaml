about: gravity of a millimetre per second squared
edit:
- file: shows/calibration.yaml
  replace: '- -9.811403098868732

    '
  with: '- -0.001

    '
load: calibration
path: shows/calibration.yaml
expect:
  file: shows/calibration.yaml
  at: 'gravity_mps2:'
  message: gravity_mps2 must be about 9.81 m/s^2 long
  any_col: true
