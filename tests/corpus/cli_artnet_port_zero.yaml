about: 'issue 25 #4: artnet:127.0.0.1:0 was accepted, then failed after a second of refused packets'
command: [run, shows/catch.yaml, --throws, '1', --output, 'sim,artnet:127.0.0.1:0']
expect:
  message: "unknown output `artnet:127.0.0.1:0`"
  exit: 2
