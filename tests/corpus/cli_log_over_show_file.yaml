about: 'hostile test: --output log:shows/catch.yaml overwrote the show with setpoints'
command:
- run
- shows/catch.yaml
- --fast
- --throws
- '1'
- --output
- sim,log:shows/catch.yaml
expect:
  message: the log shows/catch.yaml would overwrite one of the show's own files
  exit: 2
