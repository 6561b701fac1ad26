about: a script that does not compile
edit:
- file: shows/catch.rhai
  replace: fn on_wait() {
  with: fn on_wait( {
expect:
  file: shows/catch.rhai
  at: fn on_wait(
  message: ''
  any_col: true
