about: 'issue 12 #13: twist_max_rad: -5 passed check (the script calls allow_twist(twist_max_rad))'
edit:
- file: shows/catch.yaml
  replace: '  twist_max_rad: 0.3'
  with: '  twist_max_rad: -5'
expect:
  file: shows/catch.rhai
  at: 'allow_twist(twist_max_rad)'
  message: 'allow_twist(-5): the twist must be from 0 to pi radians (`twist_max_rad` is -5 in the show''s params)'
