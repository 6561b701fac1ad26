about: check exits 1 on a broken show and names the place
edit:
- file: shows/catch.yaml
  replace: '{after_s: 0.6, to: wait}'
  with: '{after_s: 0.6, to: nowhere}'
command:
- check
- shows/catch.yaml
expect:
  file: shows/catch.yaml
  at: 'to: nowhere'
  message: transition to an unknown state `nowhere`
  any_col: true
  exit: 1
