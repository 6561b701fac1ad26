about: an import with ..
edit:
- file: shows/catch.rhai
  replace: fn on_wait() {
  with: 'import "../x" as x;

    fn on_wait() {'
expect:
  file: shows/catch.rhai
  at: import "../x"
  message: imports name a file inside the show's folder
  any_col: true
