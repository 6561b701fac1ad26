about: 'hostile test: a state given twice: the first one vanished without a word'
edit:
- file: shows/catch.yaml
  replace: '  back:

    '
  with: "  throw:\n    on:\n      - {event: animation_done, to: nowhere}\n  back:\n"
expect:
  message: duplicate entry with key "throw"
