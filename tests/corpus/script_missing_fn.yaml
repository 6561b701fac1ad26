about: a state names a function the script does not have
edit:
- file: shows/catch.yaml
  replace: 'enter: on_wait'
  with: 'enter: on_waitt'
expect:
  file: shows/catch.yaml
  at: 'enter: on_waitt'
  message: the script
  any_col: true
