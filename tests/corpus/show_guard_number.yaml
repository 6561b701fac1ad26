about: 'issue 12 #17: guard "42" passed check and failed at run'
edit:
- file: shows/catch.yaml
  replace: '{after_s: 0.6, to: wait}'
  with: '{after_s: 0.6, guard: "42", to: wait}'
expect:
  file: shows/catch.yaml
  at: 'guard: "42"'
  message: 'guard `42`: a guard must be true or false, this one gives i64'
  any_col: true
