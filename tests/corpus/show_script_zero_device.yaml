about: 'issue 12 #14: a script replaced by a link to the zero device'
link:
  shows/catch.rhai: /dev/zero
expect:
  file: shows/catch.yaml
  at: 'script: catch.rhai'
  message: cannot read script
  any_col: true
