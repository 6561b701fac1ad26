about: 'issue 12 #15: 100 000 colours: start-up never ended'
edit:
- file: shows/perception.yaml
  replace: 'colors:

    '
  with: "colors:\n  c0: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c1: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c2: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c3: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c4: {hsv: [[0, 0, 0, 10, 10, 10]]}\n\
    \  c5: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c6: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c7: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c8: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c9: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c10:\
    \ {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c11: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c12: {hsv: [[0, 0, 0, 10, 10, 10]]}\n  c13: {hsv: [[0, 0, 0, 10, 10, 10]]}\n"
expect:
  file: shows/perception.yaml
  at: 'colors:'
  message: '`colors` has 17 colours, more than the 16 allowed'
  any_col: true
