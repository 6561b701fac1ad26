about: 'issue 12 #11: color("purple") was accepted and the figure was blind'
edit:
- file: shows/catch.rhai
  replace: 'fn on_catch() {'
  with: 'fn on_catch() { color("purple");'
expect:
  file: shows/catch.rhai
  at: 'color("purple")'
  message: 'color("purple"): the ball pipeline knows no colour `purple` (it knows: green, red, yellow)'
