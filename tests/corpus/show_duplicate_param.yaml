about: 'hostile test: a parameter given twice was taken silently (the last one won)'
edit:
- file: shows/catch.yaml
  replace: '  settle_s: 0.25

    '
  with: "  settle_s: 0.25\n  settle_s: 3000\n"
expect:
  file: shows/catch.yaml
  at: '  settle_s: 3000'
  message: 'params: duplicate entry with key "settle_s"'
  any_col: true
