about: 'issue 12 #11: play("moonwalk") was accepted; the message repeated unlocated every tick'
edit:
- file: shows/catch.rhai
  replace: 'fn on_catch() {'
  with: 'fn on_catch() { play("moonwalk");'
expect:
  file: shows/catch.rhai
  at: 'play("moonwalk")'
  message: 'play("moonwalk"): the show has no animation `moonwalk`'
