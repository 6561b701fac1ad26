about: 'issue 12 #7: the password file behind a link was opened and parsed'
edit:
- file: shows/catch.rhai
  replace: fn on_wait() {
  with: 'import "pw" as pw;

    fn on_wait() {'
link:
  shows/pw.rhai: /etc/passwd
expect:
  file: shows/catch.rhai
  at: import "pw"
  message: outside the show's folder
  any_col: true
