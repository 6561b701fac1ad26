about: 'issue 12 #17: a show name with NUL and ANSI escapes was printed raw'
edit:
- file: shows/catch.yaml
  replace: 'show: catch'
  with: 'show: "catch\e[2J\0"'
command:
- check
- shows/catch.yaml
expect:
  file: shows/catch.yaml
  at: 'show: "catch'
  message: the show's name must be 1 to 100 characters, none of them control characters
  any_col: true
