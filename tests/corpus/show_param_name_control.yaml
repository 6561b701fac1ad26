about: 'hostile test: a parameter name with a control character (it cannot be a script constant)'
edit:
- file: shows/catch.yaml
  replace: '  settle_s: 0.25

    '
  with: "  settle_s: 0.25\n  \"f\\eo_s\": 1\n"
expect:
  message: parameter name `f\u{1b}o_s`
