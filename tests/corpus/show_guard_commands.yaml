about: 'hostile test: a guard calling set_joint() moved the elbow whenever it was tried'
edit:
- file: shows/catch.yaml
  replace: '{after_s: 0.6, to: wait}'
  with: '{after_s: 0.6, guard: "set_joint(\"l_elbow_flex\", 2.2) == ()", to: wait}'
expect:
  file: shows/catch.yaml
  at: 'guard: "set_joint'
  message: 'calls `set_joint()`, which command the figure or the show: a guard only reads'
  any_col: true
