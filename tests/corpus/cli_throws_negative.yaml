about: 'issue 12 #17: --throws -1 got clap''s "unexpected argument"'
command:
- run
- shows/catch.yaml
- --throws
- '-1'
expect:
  message: 'invalid value ''-1'' for ''--throws <THROWS>'': must be a whole number from 1 to 100000'
  exit: 2
