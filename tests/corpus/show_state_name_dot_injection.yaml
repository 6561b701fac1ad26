about: 'issue 12 #17: a state name injected DOT into `graph`'
edit:
- file: shows/catch.yaml
  replace: '  empty_hand:

    '
  with: '  "wait\" -> \"pwned":

    '
- file: shows/catch.yaml
  replace: 'to: empty_hand}'
  with: 'to: "wait\" -> \"pwned"}'
command:
- graph
- shows/catch.yaml
expect:
  file: shows/catch.yaml
  at: 'pwned":'
  message: state name
  any_col: true
