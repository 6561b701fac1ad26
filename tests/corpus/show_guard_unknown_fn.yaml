about: 'issue 12 #17: guard "no_such_fn()" passed check and failed at run'
edit:
- file: shows/catch.yaml
  replace: '{after_s: 0.6, to: wait}'
  with: '{after_s: 0.6, guard: "no_such_fn()", to: wait}'
expect:
  file: shows/catch.yaml
  at: 'guard: "no_such_fn()"'
  message: 'guard `no_such_fn()`: calls `no_such_fn ()`, which neither the script nor the show API defines'
  any_col: true
