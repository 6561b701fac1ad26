about: 'hostile test: gravity pointing up passed check (then no ball was caught)'
edit:
- file: shows/calibration.yaml
  replace: '- -9.811403098868732

    '
  with: '- 9.811403098868732

    '
load: calibration
path: shows/calibration.yaml
expect:
  file: shows/calibration.yaml
  at: 'gravity_mps2:'
  message: gravity_mps2 points 180 degrees away from straight down
  any_col: true
