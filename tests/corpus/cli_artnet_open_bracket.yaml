about: 'issue 25 #4: artnet:[::1 (no closing bracket) was accepted'
command: [run, shows/catch.yaml, --throws, '1', --output, 'sim,artnet:[::1']
expect:
  message: "unknown output `artnet:[::1`"
  exit: 2
