about: 'issue 12 #7: a link to a script outside the show folder was imported and printed'
edit:
- file: shows/catch.rhai
  replace: fn on_wait() {
  with: 'import "lib" as lib;

    fn on_wait() {'
link:
  shows/lib.rhai: /etc/hostname
expect:
  file: shows/catch.rhai
  at: import "lib"
  message: cannot import "lib"
  any_col: true
