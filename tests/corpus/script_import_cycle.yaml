about: 'issue 12 #9: an import cycle a -> b -> a'
edit:
- file: shows/catch.rhai
  replace: fn on_wait() {
  with: 'import "a" as a;

    fn on_wait() {'
write:
  shows/a.rhai: 'import "b" as b;

    fn fa() { 1 }

    '
  shows/b.rhai: 'import "a" as a;

    fn fb() { 2 }

    '
expect:
  file: shows/catch.rhai
  at: import "a"
  message: a.rhai imports b.rhai imports a.rhai
  any_col: true
