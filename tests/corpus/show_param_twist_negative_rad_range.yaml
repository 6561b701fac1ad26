about: a twist of 100 rad
edit:
- file: shows/catch.yaml
  replace: '  twist_max_rad: 0.3'
  with: '  twist_max_rad: 100'
expect:
  file: shows/catch.yaml
  at: '  twist_max_rad: 100'
  message: parameter `twist_max_rad` (_rad) must be from
  any_col: true
