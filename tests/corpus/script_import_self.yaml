about: 'issue 12 #9: a script importing itself overflowed the stack (SIGABRT)'
edit:
- file: shows/catch.rhai
  replace: fn on_wait() {
  with: 'import "catch" as me;

    fn on_wait() {'
command:
- check
- shows/catch.yaml
expect:
  file: shows/catch.rhai
  at: import "catch"
  message: 'an import cycle: catch.rhai imports catch.rhai'
  any_col: true
