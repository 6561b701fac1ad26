about: 'issue 12 #11: colors([]) was accepted and the figure was blind'
edit:
- file: shows/juggle.rhai
  replace: 'fn on_wait() {'
  with: 'fn on_wait() { colors([]);'
path: shows/juggle.yaml
expect:
  file: shows/juggle.rhai
  at: 'colors([])'
  message: 'colors([]): give at least one ball colour'
