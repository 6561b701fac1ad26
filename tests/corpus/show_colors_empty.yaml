about: 'hostile test: colors: [] passed (perception looked for nothing)'
edit:
- file: shows/catch.yaml
  replace: 'colors: [red]'
  with: 'colors: []'
expect:
  file: shows/catch.yaml
  at: 'colors: []'
  message: '`colors: []` leaves the figure blind'
  any_col: true
