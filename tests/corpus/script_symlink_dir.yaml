about: 'issue 12 #7: a directory link escaped the sandbox'
edit:
- file: shows/catch.rhai
  replace: fn on_wait() {
  with: 'import "outside/lib" as lib;

    fn on_wait() {'
write:
  elsewhere/lib.rhai: fn f() { 1 }
link:
  shows/outside: '{sandbox}/elsewhere'
expect:
  file: shows/catch.rhai
  at: import "outside/lib"
  message: outside the show's folder
  any_col: true
