about: 'hostile test: a raw control character was reported at 1:1 ("at position 522")'
edit:
- file: shows/catch.yaml
  replace: 'initial: wait'
  with: "initial: wa\x01it"
expect:
  file: shows/catch.yaml
  at: 'initial: wa'
  message: control characters are not allowed
  any_col: true
