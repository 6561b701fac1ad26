about: a script whose top level never ends
edit:
- file: shows/catch.rhai
  replace: fn on_wait() {
  with: 'let n = 0;

    loop { n += 1; }

    fn on_wait() {'
expect:
  file: shows/catch.rhai
  at: loop {
  message: a runaway loop
  any_col: true
